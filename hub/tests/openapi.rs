//! The OpenAPI document (`hub/src/openapi.json`, served at `/openapi.json`)
//! stays true to the hub: it has the structure of OpenAPI 3.1 with every
//! `$ref` resolving; the routes in the hub's source and the described
//! operations are the same set; every described operation is routed and
//! answers without a token as its `security` says; every undescribed method
//! is refused; every (status, code) pair the source can emit is listed; the
//! JSON answers have the described shapes; and `docs/reference/http-api.md`
//! is exactly what the document renders to.
//!
//! After changing the document, rewrite the page with
//! `FLEETKB_BLESS=1 cargo test -p fleetkb-hub --test openapi`.

mod common;

use common::*;
use serde_json::{Map, Value};
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

const METHODS: [&str; 8] = [
    "get", "put", "post", "delete", "patch", "head", "options", "trace",
];

fn document() -> Value {
    serde_json::from_str(fleetkb_hub::openapi::DOCUMENT).expect("openapi.json is JSON")
}

fn hub_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Follows a local `#/a/b` reference.
fn resolve<'a>(doc: &'a Value, reference: &str) -> Option<&'a Value> {
    let pointer = reference.strip_prefix('#')?;
    doc.pointer(pointer)
}

/// Follows `$ref` until a value without one.
fn deref<'a>(doc: &'a Value, v: &'a Value) -> &'a Value {
    let mut v = v;
    for _ in 0..16 {
        match v.get("$ref").and_then(Value::as_str) {
            Some(r) => v = resolve(doc, r).unwrap_or_else(|| panic!("dangling $ref {r}")),
            None => return v,
        }
    }
    panic!("a $ref cycle")
}

fn every_ref(v: &Value, out: &mut Vec<String>) {
    match v {
        Value::Object(m) => {
            if let Some(Value::String(r)) = m.get("$ref") {
                out.push(r.clone());
            }
            m.values().for_each(|x| every_ref(x, out));
        }
        Value::Array(a) => a.iter().for_each(|x| every_ref(x, out)),
        _ => {}
    }
}

/// (path, method) of every described operation.
fn described(doc: &Value) -> BTreeSet<(String, String)> {
    let mut out = BTreeSet::new();
    for (path, item) in doc["paths"].as_object().expect("paths") {
        for m in METHODS {
            if item.get(m).is_some() {
                out.insert((path.clone(), m.to_owned()));
            }
        }
    }
    out
}

#[test]
fn the_document_is_openapi_3_1_and_every_reference_resolves() {
    let doc = document();
    let version = doc["openapi"].as_str().expect("openapi version");
    assert!(version.starts_with("3.1."), "openapi {version}");
    for key in ["title", "version", "description"] {
        assert!(doc["info"][key].is_string(), "info.{key}");
    }
    assert_eq!(
        doc["components"]["securitySchemes"]["bearer"]["scheme"],
        "bearer"
    );
    let mut refs = Vec::new();
    every_ref(&doc, &mut refs);
    assert!(refs.len() > 50, "the document uses its components");
    for r in &refs {
        assert!(resolve(&doc, r).is_some(), "dangling $ref {r}");
    }
    let mut ids = BTreeSet::new();
    for (path, item) in doc["paths"].as_object().expect("paths") {
        assert!(path.starts_with('/'), "{path}");
        // Every {name} in the path is declared once as a path parameter.
        let names: BTreeSet<&str> = path
            .split('/')
            .filter_map(|s| s.strip_prefix('{').and_then(|s| s.strip_suffix('}')))
            .collect();
        for m in METHODS {
            let Some(op) = item.get(m) else { continue };
            let what = format!("{} {path}", m.to_uppercase());
            let id = op["operationId"].as_str().expect("operationId");
            assert!(ids.insert(id.to_owned()), "{what}: operationId {id} twice");
            assert!(op["summary"].is_string(), "{what}: summary");
            assert!(op["x-fleetkb-who"].is_string(), "{what}: x-fleetkb-who");
            let responses = op["responses"].as_object().expect("responses");
            assert!(!responses.is_empty(), "{what}: responses");
            for status in responses.keys() {
                assert!(
                    status.len() == 3 && status.parse::<u16>().is_ok(),
                    "{what}: status {status}"
                );
            }
            let mut declared = BTreeSet::new();
            let params = item["parameters"]
                .as_array()
                .into_iter()
                .flatten()
                .chain(op["parameters"].as_array().into_iter().flatten());
            for p in params {
                let p = deref(&doc, p);
                assert!(p["schema"].is_object(), "{what}: parameter schema");
                if p["in"] == "path" {
                    assert_eq!(p["required"], true, "{what}: path parameters are required");
                    declared.insert(p["name"].as_str().expect("name"));
                }
            }
            assert_eq!(declared, names, "{what}: path parameters");
        }
    }
}

/// The text inside the parentheses that open at `open` (just past `(`).
fn balanced(text: &str, open: usize) -> &str {
    let mut depth = 1;
    for (i, c) in text[open..].char_indices() {
        match c {
            '(' => depth += 1,
            ')' => {
                depth -= 1;
                if depth == 0 {
                    return &text[open..open + i];
                }
            }
            _ => {}
        }
    }
    &text[open..]
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("read hub/src") {
        let path = entry.expect("entry").path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// (path, method) of every `.route("...", get(..).post(..))` in hub/src, so
/// a route added anywhere in the hub is seen.
fn routed_in_source() -> BTreeSet<(String, String)> {
    let mut files = Vec::new();
    rust_files(&hub_dir().join("src"), &mut files);
    let mut out = BTreeSet::new();
    for file in files {
        let text = std::fs::read_to_string(&file).expect("read source");
        let mut rest = text.as_str();
        while let Some(at) = rest.find(".route(") {
            let args = balanced(rest, at + ".route(".len());
            rest = &rest[at + 1..];
            let args = args.trim_start();
            let Some(after_quote) = args.strip_prefix('"') else {
                continue;
            };
            let end = after_quote.find('"').expect("closing quote");
            let path = &after_quote[..end];
            // Method routers at the top level of the second argument.
            let handlers = &after_quote[end + 1..];
            let mut depth = 0;
            for (i, c) in handlers.char_indices() {
                match c {
                    '(' => {
                        if depth == 0 {
                            let start = handlers[..i]
                                .rfind(|ch: char| !(ch.is_ascii_alphanumeric() || ch == '_'))
                                .map_or(0, |s| s + 1);
                            let name = &handlers[start..i];
                            let before = handlers[..start].trim_end();
                            let chained_or_first = before.ends_with('.') || before.ends_with(',');
                            if METHODS.contains(&name) && chained_or_first {
                                out.insert((path.to_owned(), name.to_owned()));
                            }
                        }
                        depth += 1;
                    }
                    ')' => depth -= 1,
                    _ => {}
                }
            }
        }
    }
    out
}

#[test]
fn every_route_is_described_and_every_description_is_routed() {
    let doc = document();
    let routed = routed_in_source();
    assert!(routed.len() >= 20, "found the routes: {routed:?}");
    let described = described(&doc);
    // axum answers HEAD on every GET route; describing HEAD is optional.
    let missing: Vec<_> = routed.difference(&described).collect();
    let unrouted: Vec<_> = described
        .iter()
        .filter(|(p, m)| {
            !(routed.contains(&(p.clone(), m.clone()))
                || m == "head" && routed.contains(&(p.clone(), "get".to_owned())))
        })
        .collect();
    assert!(
        missing.is_empty(),
        "routes the hub serves but hub/src/openapi.json does not describe: {missing:?}"
    );
    assert!(
        unrouted.is_empty(),
        "operations hub/src/openapi.json describes but no route serves: {unrouted:?}"
    );
}

/// A concrete path for a templated one.
fn concrete(path: &str) -> String {
    path.replace("{fleet}", "lab")
        .replace("{kind}", "actions")
        .replace("{id}", "x")
        .replace("{robot}", "r1")
}

#[tokio::test]
async fn described_operations_are_routed_answer_as_their_security_says_and_others_are_refused() {
    let t = TestHub::new(1);
    let doc = document();
    let global_open = doc["security"].as_array().is_some_and(Vec::is_empty);
    for (path, item) in doc["paths"].as_object().expect("paths") {
        let url = concrete(path);
        for m in ["get", "put", "post", "delete", "patch"] {
            let answer = t.call(&m.to_uppercase(), &url, None, &[], "").await;
            let what = format!("{} {url}", m.to_uppercase());
            let text = answer.text();
            let Some(op) = item.get(m) else {
                assert_eq!(answer.status, 400, "{what}: undescribed method: {text}");
                assert!(text.contains("is not allowed"), "{what}: {text}");
                continue;
            };
            assert!(!text.contains("no such endpoint"), "{what} is not routed");
            let open = match op.get("security") {
                Some(s) => s.as_array().is_some_and(Vec::is_empty),
                None => global_open,
            };
            if open {
                assert_eq!(answer.status, 200, "{what} needs no token: {text}");
            } else {
                assert_eq!(answer.status, 401, "{what} needs a token: {text}");
                assert_eq!(answer.json()["error"], "unauthorized", "{what}");
            }
            let status = answer.status.as_str().to_owned();
            assert!(
                op["responses"].get(&status).is_some(),
                "{what}: answered {status}, which the document does not list"
            );
        }
    }
}

/// The status alone: event streams never end, so the body is not read.
async fn status_of(t: &TestHub, method: &str, path: &str, token: &str) -> u16 {
    use tower::ServiceExt;
    let req = axum::http::Request::builder()
        .method(method)
        .uri(path)
        .header("authorization", format!("Bearer {token}"))
        .body(axum::body::Body::empty())
        .expect("request");
    let res = t.app.clone().oneshot(req).await.expect("infallible router");
    res.status().as_u16()
}

#[tokio::test]
async fn who_may_call_each_operation_is_what_the_document_says() {
    let t = TestHub::new(1);
    let doc = document();
    for (path, item) in doc["paths"].as_object().expect("paths") {
        let url = concrete(path);
        for m in METHODS {
            let Some(op) = item.get(m) else { continue };
            let method = m.to_uppercase();
            let who = op["x-fleetkb-who"].as_str().expect("x-fleetkb-who");
            // (token, may it pass the role check?)
            let expect: &[(&str, bool)] = match who {
                "anyone" => &[],
                "any member" | "member" => {
                    &[("tok-viewer", true), ("tok-r1", true), ("tok-op", true)]
                }
                "robot, operator" => &[("tok-viewer", false), ("tok-r1", true), ("tok-op", true)],
                "operator" => &[("tok-viewer", false), ("tok-r1", false), ("tok-op", true)],
                "that robot" => &[("tok-viewer", false), ("tok-op", false), ("tok-r1", true)],
                "nobody" => &[("tok-viewer", false), ("tok-r1", false), ("tok-op", false)],
                other => panic!("{method} {path}: unknown x-fleetkb-who {other:?}"),
            };
            for (token, allowed) in expect {
                let status = status_of(&t, &method, &url, token).await;
                assert_ne!(status, 401, "{method} {url} with {token}");
                assert_eq!(
                    status != 403,
                    *allowed,
                    "{method} {url} with {token}: {status}, but the document says {who}"
                );
            }
            // Another fleet's token never passes where a fleet is named
            // ("any member" means a member of any fleet).
            if !matches!(who, "anyone" | "any member") {
                assert_eq!(
                    status_of(&t, &method, &url, "tok-x1").await,
                    403,
                    "{method} {url}"
                );
            }
        }
    }
}

#[tokio::test]
async fn the_served_document_is_the_checked_in_one() {
    let t = TestHub::new(1);
    let answer = t.call("GET", "/openapi.json", None, &[], "").await;
    assert_eq!(answer.status, 200);
    assert_eq!(
        answer.header("content-type").as_deref(),
        Some("application/json")
    );
    let on_disk = std::fs::read_to_string(hub_dir().join("src/openapi.json")).expect("read");
    assert_eq!(answer.text(), on_disk);
}

fn status_number(name: &str) -> u16 {
    match name {
        "BAD_REQUEST" => 400,
        "UNAUTHORIZED" => 401,
        "FORBIDDEN" => 403,
        "NOT_FOUND" => 404,
        "REQUEST_TIMEOUT" => 408,
        "CONFLICT" => 409,
        "PRECONDITION_FAILED" => 412,
        "MISDIRECTED_REQUEST" => 421,
        "PAYLOAD_TOO_LARGE" => 413,
        "UNSUPPORTED_MEDIA_TYPE" => 415,
        "UNPROCESSABLE_ENTITY" => 422,
        "INTERNAL_SERVER_ERROR" => 500,
        "SERVICE_UNAVAILABLE" => 503,
        "INSUFFICIENT_STORAGE" => 507,
        other => panic!("StatusCode::{other}: add it here and to x-error-codes"),
    }
}

/// Every `StatusCode::NAME, "code"` pair in hub/src: how every `ApiError`
/// is made (the helpers `bad_request`, `not_found`... too).
fn error_pairs_in_source() -> BTreeSet<(u16, String)> {
    let mut files = Vec::new();
    rust_files(&hub_dir().join("src"), &mut files);
    let mut out = BTreeSet::new();
    for file in files {
        let text = std::fs::read_to_string(&file).expect("read source");
        let flat: String = text.split_whitespace().collect::<Vec<_>>().join(" ");
        let mut rest = flat.as_str();
        while let Some(at) = rest.find("StatusCode::") {
            rest = &rest[at + "StatusCode::".len()..];
            let name_end = rest
                .find(|c: char| !(c.is_ascii_uppercase() || c == '_'))
                .unwrap_or(rest.len());
            let name = &rest[..name_end];
            let Some(code) = rest[name_end..].strip_prefix(", \"") else {
                continue;
            };
            let code = &code[..code.find('"').expect("closing quote")];
            out.insert((status_number(name), code.to_owned()));
        }
    }
    out
}

#[test]
fn every_error_code_the_hub_emits_is_listed_with_its_status() {
    let doc = document();
    let listed: BTreeSet<(u16, String)> = doc["x-error-codes"]
        .as_array()
        .expect("x-error-codes")
        .iter()
        .map(|e| {
            (
                e["status"].as_u64().expect("status") as u16,
                e["code"].as_str().expect("code").to_owned(),
            )
        })
        .collect();
    let emitted = error_pairs_in_source();
    assert_eq!(
        emitted, listed,
        "the (status, code) pairs of hub/src and of x-error-codes in hub/src/openapi.json differ"
    );
    let schema_codes: BTreeSet<String> =
        doc["components"]["schemas"]["Error"]["properties"]["error"]["enum"]
            .as_array()
            .expect("Error.error enum")
            .iter()
            .map(|c| c.as_str().expect("code").to_owned())
            .collect();
    let listed_codes: BTreeSet<String> = listed.into_iter().map(|(_, c)| c).collect();
    assert_eq!(schema_codes, listed_codes);
}

/// Checks a JSON value against the subset of JSON Schema the document
/// uses: type, required, properties, items, enum, const, oneOf, pattern
/// (anchored), additionalProperties false.
fn conforms(doc: &Value, schema: &Value, v: &Value, at: &str) -> Result<(), String> {
    let schema = deref(doc, schema);
    if let Some(options) = schema.get("oneOf").and_then(Value::as_array) {
        let ok = options
            .iter()
            .filter(|s| conforms(doc, s, v, at).is_ok())
            .count();
        return if ok == 1 {
            Ok(())
        } else {
            Err(format!("{at}: {v} matches {ok} of the oneOf"))
        };
    }
    if let Some(allowed) = schema.get("enum").and_then(Value::as_array)
        && !allowed.contains(v)
    {
        return Err(format!("{at}: {v} is not one of {allowed:?}"));
    }
    if let Some(c) = schema.get("const")
        && c != v
    {
        return Err(format!("{at}: {v} is not {c}"));
    }
    let types: Vec<&str> = match schema.get("type") {
        Some(Value::String(t)) => vec![t.as_str()],
        Some(Value::Array(a)) => a.iter().filter_map(Value::as_str).collect(),
        _ => Vec::new(),
    };
    let type_of = match v {
        Value::Null => "null",
        Value::Bool(_) => "boolean",
        Value::Number(n) if n.is_u64() || n.is_i64() => "integer",
        Value::Number(_) => "number",
        Value::String(_) => "string",
        Value::Array(_) => "array",
        Value::Object(_) => "object",
    };
    let allowed = types.contains(&type_of) || type_of == "integer" && types.contains(&"number");
    if !types.is_empty() && !allowed {
        return Err(format!("{at}: {v} is {type_of}, not {types:?}"));
    }
    if let (Some(p), Value::String(s)) = (schema.get("pattern").and_then(Value::as_str), v) {
        // The patterns here are simple character classes; check the shape
        // of the common ones rather than linking a regex engine.
        let hex40 = p == "^[0-9a-f]{40}$";
        if hex40 && !(s.len() == 40 && s.bytes().all(|b| b.is_ascii_hexdigit())) {
            return Err(format!("{at}: {s:?} is not 40 hex digits"));
        }
    }
    if let Value::Object(m) = v {
        let props = schema.get("properties").and_then(Value::as_object);
        for r in schema
            .get("required")
            .and_then(Value::as_array)
            .into_iter()
            .flatten()
        {
            let r = r.as_str().expect("required name");
            if !m.contains_key(r) {
                return Err(format!("{at}: required {r:?} is missing"));
            }
        }
        if let Some(props) = props {
            for (k, x) in m {
                match props.get(k) {
                    Some(s) => conforms(doc, s, x, &format!("{at}.{k}"))?,
                    None => return Err(format!("{at}: {k:?} is not described")),
                }
            }
        }
    }
    if let (Value::Array(a), Some(items)) = (v, schema.get("items")) {
        for (i, x) in a.iter().enumerate() {
            conforms(doc, items, x, &format!("{at}[{i}]"))?;
        }
    }
    Ok(())
}

fn json_schema<'a>(doc: &'a Value, path: &str, method: &str, status: &str) -> &'a Value {
    let op = &doc["paths"][path][method];
    let response = deref(doc, &op["responses"][status]);
    &response["content"]["application/json"]["schema"]
}

#[tokio::test]
async fn json_answers_have_the_described_shapes() {
    use fleetkb_core::patch::Op;
    let t = TestHub::new(2);
    let doc = document();
    // A conflict (r1 deletes the cup while r2 changes it), so that records,
    // reasons and resolutions are checked too.
    let c0 = t.fleet().head().expect("head");
    let created = t
        .push("r1", "urn:p:1", c0, create("objects/cup", "cup"))
        .await;
    let c1 = t.fleet().known_commit(&created.head).expect("known");
    t.push("r1", "urn:p:2", c1, whole(Op::Delete, "objects/cup", "cup"))
        .await;
    let pushed = t
        .post_patch(
            "r2",
            patch_text(
                "urn:p:3",
                &created.head,
                vec![add("objects/cup", "cup", "mug")],
            ),
        )
        .await;
    let conflict = pushed.json()["conflicts"][0]
        .as_str()
        .expect("the push opened a conflict")
        .to_owned();
    let record_path = format!("/fleets/lab/conflicts/{conflict}");
    let open_record = t
        .call("GET", &record_path, Some("tok-viewer"), &[], "")
        .await;
    let resolved = t
        .call(
            "POST",
            &format!("{record_path}/resolve"),
            Some("tok-op"),
            &[("content-type", "application/json")],
            r#"{"take": "theirs", "message": "keep the mug"}"#,
        )
        .await;
    let resolved_record = t
        .call("GET", &record_path, Some("tok-viewer"), &[], "")
        .await;
    let ttl = [("content-type", "text/turtle")];
    let put = t
        .call(
            "PUT",
            "/fleets/lab/items/objects/plate",
            Some("tok-r1"),
            &ttl,
            valid_ntriples("objects/plate", "plate"),
        )
        .await;
    let get = |path: &'static str| t.call("GET", path, Some("tok-viewer"), &[], "");
    let cases: Vec<(&str, &str, &str, &str, Value)> =
        vec![
        ("/fleets", "get", "200", "/fleets", get("/fleets").await.json()),
        ("/fleets/{fleet}", "get", "200", "/fleets/lab", get("/fleets/lab").await.json()),
        ("/fleets/{fleet}/log", "get", "200", "log", get("/fleets/lab/log").await.json()),
        ("/fleets/{fleet}/items", "get", "200", "items", get("/fleets/lab/items").await.json()),
        ("/fleets/{fleet}/changes", "post", "201", "POST changes", pushed.json()),
        ("/fleets/{fleet}/conflicts/{id}", "get", "200", "open record", open_record.json()),
        ("/fleets/{fleet}/conflicts/{id}/resolve", "post", "200", "resolve", resolved.json()),
        ("/fleets/{fleet}/conflicts/{id}", "get", "200", "resolved record", resolved_record.json()),
        (
            "/fleets/{fleet}/conflicts",
            "get",
            "200",
            "conflicts?state=all",
            get("/fleets/lab/conflicts?state=all").await.json(),
        ),
        ("/fleets/{fleet}/items/{kind}/{id}", "put", "201", "PUT item", put.json()),
        (
            "/fleets/{fleet}/log",
            "get",
            "400",
            "log?limit=0",
            get("/fleets/lab/log?limit=0").await.json(),
        ),
        (
            "/fleets/{fleet}/live/{robot}",
            "put",
            "200",
            "PUT live",
            t.call(
                "PUT",
                "/fleets/lab/live/r1?ttl=5",
                Some("tok-r1"),
                &ttl,
                "<http://example.org/a> <http://example.org/b> <http://example.org/c> .\n",
            )
            .await
            .json(),
        ),
        (
            "/fleets/{fleet}/update",
            "post",
            "200",
            "POST update",
            t.call(
                "POST",
                "/fleets/lab/update",
                Some("tok-op"),
                &[("content-type", "application/sparql-update")],
                "DELETE WHERE { GRAPH <https://kb.example.org/lab/objects/plate> { ?s ?p ?o } }",
            )
            .await
            .json(),
        ),
        (
            "/fleets/{fleet}/robots",
            "get",
            "200",
            "robots",
            get("/fleets/lab/robots").await.json(),
        ),
    ];
    assert_eq!(resolved_record.json()["state"], "resolved");
    for (path, method, status, what, value) in &cases {
        let schema = json_schema(&doc, path, method, status);
        assert!(schema.is_object(), "{what}: no JSON schema for {status}");
        if let Err(e) = conforms(&doc, schema, value, "$") {
            panic!("{what}: {e}\n{value:#}");
        }
    }
    assert_eq!(put.status, 201);
}

// ---------------------------------------------------------------------------
// docs/reference/http-api.md, rendered from the document.

fn anchor(name: &str) -> String {
    name.to_ascii_lowercase()
}

/// A schema as a short type expression with links to the schemas section.
fn type_of(schema: &Value) -> String {
    if let Some(r) = schema.get("$ref").and_then(Value::as_str) {
        let name = r.rsplit('/').next().unwrap_or(r);
        return format!("[{name}](#{})", anchor(name));
    }
    if let Some(options) = schema.get("oneOf").and_then(Value::as_array) {
        return options.iter().map(type_of).collect::<Vec<_>>().join(" or ");
    }
    if let Some(values) = schema.get("enum").and_then(Value::as_array) {
        return values
            .iter()
            .map(|v| format!("`{}`", v.as_str().map_or(v.to_string(), str::to_owned)))
            .collect::<Vec<_>>()
            .join(", ");
    }
    if let Some(c) = schema.get("const") {
        return format!("`{}`", c.as_str().unwrap_or_default().escape_debug());
    }
    let base = match schema.get("type") {
        Some(Value::String(t)) if t == "array" => {
            format!("array of {}", type_of(&schema["items"]))
        }
        Some(Value::String(t)) => t.clone(),
        Some(Value::Array(a)) => a
            .iter()
            .filter_map(Value::as_str)
            .collect::<Vec<_>>()
            .join(" or "),
        _ => "any".to_owned(),
    };
    let mut extra = Vec::new();
    if let Some(p) = schema.get("pattern").and_then(Value::as_str) {
        extra.push(format!("`{p}`"));
    }
    if let Some(f) = schema.get("format").and_then(Value::as_str) {
        extra.push(f.to_owned());
    }
    match (schema.get("minimum"), schema.get("maximum")) {
        (Some(lo), Some(hi)) => extra.push(format!("{lo} to {hi}")),
        (Some(lo), None) => extra.push(format!("at least {lo}")),
        _ => {}
    }
    if let Some(d) = schema.get("default") {
        extra.push(format!(
            "default `{}`",
            d.as_str().map_or(d.to_string(), str::to_owned)
        ));
    }
    if extra.is_empty() {
        base
    } else {
        format!("{base} ({})", extra.join(", "))
    }
}

fn cell(text: &str) -> String {
    text.replace('|', "\\|").replace('\n', " ")
}

fn media_list(content: Option<&Map<String, Value>>) -> String {
    content.map_or("none".to_owned(), |c| {
        c.keys()
            .map(|k| format!("`{k}`"))
            .collect::<Vec<_>>()
            .join(", ")
    })
}

fn render_operation(doc: &Value, out: &mut String, path: &str, method: &str, op: &Value) {
    let item = &doc["paths"][path];
    let _ = writeln!(out, "### `{} {path}`\n", method.to_uppercase());
    let _ = writeln!(
        out,
        "{}. Who: {}.\n",
        op["summary"].as_str().unwrap_or_default(),
        op["x-fleetkb-who"].as_str().unwrap_or_default()
    );
    if let Some(d) = op["description"].as_str() {
        let _ = writeln!(out, "{d}\n");
    }
    let params: Vec<&Value> = item["parameters"]
        .as_array()
        .into_iter()
        .flatten()
        .chain(op["parameters"].as_array().into_iter().flatten())
        .map(|p| deref(doc, p))
        .collect();
    if !params.is_empty() {
        let _ = writeln!(
            out,
            "| parameter | in | type | required | meaning |\n|---|---|---|---|---|"
        );
        for p in params {
            let _ = writeln!(
                out,
                "| `{}` | {} | {} | {} | {} |",
                p["name"].as_str().unwrap_or_default(),
                p["in"].as_str().unwrap_or_default(),
                cell(&type_of(&p["schema"])),
                if p["required"] == true { "yes" } else { "no" },
                cell(p["description"].as_str().unwrap_or_default()),
            );
        }
        out.push('\n');
    }
    if let Some(body) = op.get("requestBody") {
        let body = deref(doc, body);
        let content = body["content"].as_object();
        let _ = write!(out, "Request body: {}", media_list(content));
        if let Some(d) = body["description"].as_str() {
            let _ = write!(out, ". {d}");
        }
        if let Some(schema) = content
            .and_then(|c| c.get("application/json"))
            .map(|j| &j["schema"])
        {
            let _ = write!(out, " JSON: {}.", type_of(schema));
        }
        out.push_str("\n\n");
    }
    let _ = writeln!(out, "| status | body | meaning |\n|---|---|---|");
    for (status, response) in op["responses"].as_object().into_iter().flatten() {
        let response = deref(doc, response);
        let content = response["content"].as_object();
        let body = match content.and_then(|c| c.get("application/json")) {
            Some(j) if content.is_some_and(|c| c.len() == 1) => {
                format!("`application/json`: {}", type_of(&j["schema"]))
            }
            _ => media_list(content),
        };
        let mut meaning = response["description"]
            .as_str()
            .unwrap_or_default()
            .to_owned();
        for h in response["headers"]
            .as_object()
            .into_iter()
            .flatten()
            .map(|(k, _)| k)
        {
            let _ = write!(meaning, " Header `{h}`.");
        }
        let _ = writeln!(out, "| {status} | {} | {} |", cell(&body), cell(&meaning));
    }
    out.push('\n');
}

/// One table row per property, and rows `name.child` / `name[].child` for
/// the properties of inline objects, so nested shapes are not hidden.
fn property_rows(
    out: &mut String,
    prefix: &str,
    props: &Map<String, Value>,
    required: &BTreeSet<&str>,
) {
    for (p, s) in props {
        let name = format!("{prefix}{p}");
        let _ = writeln!(
            out,
            "| `{name}` | {} | {} | {} |",
            cell(&type_of(s)),
            if required.contains(p.as_str()) {
                "yes"
            } else {
                "no"
            },
            cell(s["description"].as_str().unwrap_or_default())
        );
        let (inner, path) = if s["type"] == "array" {
            (&s["items"], format!("{name}[]."))
        } else {
            (s, format!("{name}."))
        };
        if let Some(children) = inner["properties"].as_object() {
            let inner_required: BTreeSet<&str> = inner["required"]
                .as_array()
                .into_iter()
                .flatten()
                .filter_map(Value::as_str)
                .collect();
            property_rows(out, &path, children, &inner_required);
        }
    }
}

fn render(doc: &Value) -> String {
    let mut out = String::new();
    out.push_str("# HTTP API reference\n\n");
    out.push_str(
        "<!-- Rendered from hub/src/openapi.json by hub/tests/openapi.rs; do not edit by hand. \
         After changing the document run `FLEETKB_BLESS=1 cargo test -p fleetkb-hub --test openapi`. -->\n\n",
    );
    let _ = writeln!(
        out,
        "{}\n",
        doc["info"]["description"].as_str().unwrap_or_default()
    );
    out.push_str(
        "The hub serves this description as OpenAPI 3.1 at `GET /openapi.json` (no token \
         needed), for client generators and API browsers. The formats the API carries have \
         their own pages: [RDF Patch](rdf-patch.md), [vocabulary](vocabulary.md), \
         [fleet files](fleet-toml.md).\n\n",
    );
    out.push_str("## Errors\n\nEvery error answer is `{\"error\": CODE, \"message\": TEXT, \"details\": [...]}` (schema [Error](#error)).\n\n");
    out.push_str("| code | status | when |\n|---|---|---|\n");
    for e in doc["x-error-codes"].as_array().into_iter().flatten() {
        let _ = writeln!(
            out,
            "| `{}` | {} | {} |",
            e["code"].as_str().unwrap_or_default(),
            e["status"],
            cell(e["meaning"].as_str().unwrap_or_default())
        );
    }
    out.push_str("\n## Endpoints\n\n| method and path | who | what |\n|---|---|---|\n");
    let mut by_tag: BTreeMap<String, Vec<(String, String)>> = BTreeMap::new();
    for (path, item) in doc["paths"].as_object().into_iter().flatten() {
        for m in METHODS {
            let Some(op) = item.get(m) else { continue };
            let _ = writeln!(
                out,
                "| [`{} {path}`](#{}) | {} | {} |",
                m.to_uppercase(),
                heading_anchor(&format!("{} {path}", m.to_uppercase())),
                op["x-fleetkb-who"].as_str().unwrap_or_default(),
                cell(op["summary"].as_str().unwrap_or_default())
            );
            let tag = op["tags"][0].as_str().unwrap_or("other").to_owned();
            by_tag
                .entry(tag)
                .or_default()
                .push((path.clone(), m.to_owned()));
        }
    }
    out.push('\n');
    for tag in doc["tags"].as_array().into_iter().flatten() {
        let name = tag["name"].as_str().unwrap_or_default();
        let _ = writeln!(
            out,
            "## {}{}\n\n{}\n",
            name[..1].to_uppercase(),
            &name[1..],
            tag["description"].as_str().unwrap_or_default()
        );
        for (path, m) in by_tag.remove(name).unwrap_or_default() {
            render_operation(doc, &mut out, &path, &m, &doc["paths"][&path][&m]);
        }
    }
    assert!(
        by_tag.is_empty(),
        "operations with undeclared tags: {by_tag:?}"
    );
    out.push_str("## Schemas\n\n");
    for (name, schema) in doc["components"]["schemas"]
        .as_object()
        .into_iter()
        .flatten()
    {
        let _ = writeln!(out, "### {name}\n");
        if let Some(d) = schema["description"].as_str() {
            let _ = writeln!(out, "{d}\n");
        }
        match schema["properties"].as_object() {
            Some(props) => {
                let required: BTreeSet<&str> = schema["required"]
                    .as_array()
                    .into_iter()
                    .flatten()
                    .filter_map(Value::as_str)
                    .collect();
                let _ = writeln!(
                    out,
                    "| property | type | required | meaning |\n|---|---|---|---|"
                );
                property_rows(&mut out, "", props, &required);
                if schema["additionalProperties"] == false {
                    out.push_str("\nNo other property is accepted.\n");
                }
            }
            None => {
                let _ = writeln!(out, "{}", type_of(schema));
            }
        }
        out.push('\n');
    }
    out.trim_end().to_owned() + "\n"
}

/// The anchor GitHub gives a heading `` `GET /fleets/{fleet}` ``.
fn heading_anchor(text: &str) -> String {
    text.to_ascii_lowercase()
        .chars()
        .filter_map(|c| match c {
            ' ' => Some('-'),
            c if c.is_ascii_alphanumeric() || c == '-' || c == '_' => Some(c),
            _ => None,
        })
        .collect()
}

#[test]
fn the_http_api_page_is_rendered_from_the_document() {
    let page = hub_dir().join("../docs/reference/http-api.md");
    let rendered = render(&document());
    if std::env::var("FLEETKB_BLESS").is_ok_and(|v| v == "1") {
        std::fs::write(&page, &rendered).expect("write docs/reference/http-api.md");
        return;
    }
    let on_disk = std::fs::read_to_string(&page).unwrap_or_default();
    assert!(
        on_disk == rendered,
        "docs/reference/http-api.md is not what hub/src/openapi.json renders to; \
         run `FLEETKB_BLESS=1 cargo test -p fleetkb-hub --test openapi` and commit the page"
    );
}

//! The SPARQL endpoints through the router (`oneshot`): the default graph
//! and dataset parameters, result formats, time travel, errors, limits,
//! updates as commits and the graph store. Every rejected request is
//! checked to leave main's head where it was.

mod sparql_support;

use axum::body::Body;
use axum::http::{Request, StatusCode, header};
use sparql_support::*;
use std::time::Duration;

fn ask_json() -> &'static str {
    "application/sparql-results+json"
}

#[tokio::test]
async fn the_default_graph_is_the_union_of_items_and_live_graphs_and_items_are_named() {
    let hub = TestHub::new(SparqlLimits::default());
    hub.put_ontology("a", "<http://x/s> <http://x/p> \"in a\" .")
        .await;
    hub.put_ontology("b", "<http://x/s> <http://x/p> \"in b\" .")
        .await;
    let live = hub
        .send(
            Request::put("/fleets/test/live/robot-1?ttl=60")
                .header(header::AUTHORIZATION, format!("Bearer {ROBOT}"))
                .header(header::CONTENT_TYPE, "text/turtle")
                .body(Body::from("<http://x/s> <http://x/p> \"live\" ."))
                .expect("request"),
        )
        .await;
    assert_eq!(live.status, StatusCode::OK, "{live:?}");

    let all = hub
        .query(
            READER,
            "SELECT ?o WHERE { <http://x/s> <http://x/p> ?o } ORDER BY ?o",
            ask_json(),
        )
        .await;
    assert_eq!(all.status, StatusCode::OK, "{all:?}");
    let values: Vec<String> = all
        .bindings()
        .iter()
        .map(|b| b["o"]["value"].as_str().unwrap_or("").to_owned())
        .collect();
    assert_eq!(values, ["in a", "in b", "live"]);

    let named = hub
        .query(
            READER,
            &format!("ASK {{ GRAPH <{BASE}ontology/a> {{ <http://x/s> <http://x/p> \"in a\" }} }}"),
            ask_json(),
        )
        .await;
    assert!(named.boolean(), "{named:?}");
    let not_there = hub
        .query(
            READER,
            &format!("ASK {{ GRAPH <{BASE}ontology/a> {{ <http://x/s> <http://x/p> \"in b\" }} }}"),
            ask_json(),
        )
        .await;
    assert!(!not_there.boolean());
}

#[tokio::test]
async fn protocol_dataset_parameters_replace_the_default_dataset() {
    let hub = TestHub::new(SparqlLimits::default());
    hub.put_ontology("a", "<http://x/s> <http://x/p> \"in a\" .")
        .await;
    hub.put_ontology("b", "<http://x/s> <http://x/p> \"in b\" .")
        .await;
    let a = encode(&format!("{BASE}ontology/a"));
    let b = encode(&format!("{BASE}ontology/b"));
    let q = encode("SELECT ?o WHERE { <http://x/s> <http://x/p> ?o }");
    let cases: &[(String, Vec<&str>)] = &[
        (format!("query={q}&default-graph-uri={a}"), vec!["in a"]),
        (format!("query={q}&default-graph-uri={b}"), vec!["in b"]),
        (
            format!("query={q}&default-graph-uri={a}&default-graph-uri={b}"),
            vec!["in a", "in b"],
        ),
        (format!("query={q}&named-graph-uri={a}"), vec![]),
    ];
    for (params, expected) in cases {
        let reply = hub.query_get(READER, params, ask_json()).await;
        assert_eq!(reply.status, StatusCode::OK, "{params}: {reply:?}");
        let mut got: Vec<String> = reply
            .bindings()
            .iter()
            .map(|b| b["o"]["value"].as_str().unwrap_or("").to_owned())
            .collect();
        got.sort();
        assert_eq!(&got, expected, "{params}");
    }
    // FROM in the query applies when the request names no dataset.
    let from = hub
        .query(
            READER,
            &format!("SELECT ?o FROM <{BASE}ontology/b> WHERE {{ ?s ?p ?o }}"),
            ask_json(),
        )
        .await;
    assert_eq!(from.bindings().len(), 1);
}

#[tokio::test]
async fn results_come_in_every_documented_format() {
    let hub = TestHub::new(SparqlLimits::default());
    hub.put_ontology("a", "<http://x/s> <http://x/p> \"v\" .")
        .await;
    let select = "SELECT ?s ?o WHERE { ?s <http://x/p> ?o }";
    let construct = "CONSTRUCT { ?s <http://x/q> ?o } WHERE { ?s <http://x/p> ?o }";
    let cases: &[(&str, &str, &str, &str)] = &[
        (
            select,
            "",
            "application/sparql-results+json",
            "\"bindings\"",
        ),
        (
            select,
            "application/sparql-results+xml",
            "application/sparql-results+xml",
            "<sparql",
        ),
        (select, "text/csv", "text/csv", "s,o"),
        (
            select,
            "text/tab-separated-values",
            "text/tab-separated-values",
            "?s\t?o",
        ),
        (
            "ASK { ?s ?p ?o }",
            "application/sparql-results+xml",
            "application/sparql-results+xml",
            "<boolean>true</boolean>",
        ),
        (construct, "", "text/turtle", "<http://x/q>"),
        (
            construct,
            "application/n-triples",
            "application/n-triples",
            "<http://x/s> <http://x/q> \"v\" .",
        ),
        (
            construct,
            "application/ld+json",
            "application/ld+json",
            "http://x/q",
        ),
        (
            construct,
            "application/rdf+xml",
            "application/rdf+xml",
            "rdf:RDF",
        ),
        (
            "DESCRIBE <http://x/s>",
            "application/n-triples",
            "application/n-triples",
            "<http://x/s> <http://x/p> \"v\" .",
        ),
    ];
    for (query, accept, mime, needle) in cases {
        let reply = hub.query(READER, query, accept).await;
        assert_eq!(
            reply.status,
            StatusCode::OK,
            "{query} as {accept}: {reply:?}"
        );
        assert!(
            reply.content_type.starts_with(mime),
            "{query} as {accept}: {}",
            reply.content_type
        );
        assert!(
            reply.body.contains(needle),
            "{query} as {accept}: {}",
            reply.body
        );
    }
}

#[tokio::test]
async fn commit_parameter_queries_that_version_and_unknown_commits_are_404() {
    let hub = TestHub::new(SparqlLimits::default());
    hub.put_ontology("a", "<http://x/s> <http://x/p> \"old\" .")
        .await;
    let old = hub.head();
    hub.put_ontology("a", "<http://x/s> <http://x/p> \"new\" .")
        .await;
    let q = encode("SELECT ?o WHERE { <http://x/s> <http://x/p> ?o }");
    for (commit, expected) in [(Some(old.as_str()), "old"), (None, "new")] {
        let params = match commit {
            Some(c) => format!("query={q}&commit={c}"),
            None => format!("query={q}"),
        };
        // Twice: the second read of a past commit comes from the cache.
        for _ in 0..2 {
            let reply = hub.query_get(READER, &params, ask_json()).await;
            let got = reply.bindings();
            assert_eq!(got.len(), 1, "{params}: {reply:?}");
            assert_eq!(got[0]["o"]["value"], expected);
        }
    }
    let unknown = hub
        .query_get(
            READER,
            &format!("query={q}&commit={}", "0".repeat(40)),
            ask_json(),
        )
        .await;
    assert_eq!(unknown.status, StatusCode::NOT_FOUND);
    assert_eq!(unknown.error_code(), "unknown_commit");
}

#[tokio::test]
async fn bad_requests_get_their_documented_errors() {
    let hub = TestHub::new(SparqlLimits::default());
    let head = hub.head();
    let syntax = hub
        .query(READER, "SELECT * WHERE {\n  ?s ?p \n", ask_json())
        .await;
    assert_eq!(syntax.status, StatusCode::BAD_REQUEST);
    assert_eq!(syntax.error_code(), "parse_error");
    let details = &syntax.json()["details"][0];
    assert!(
        details["line"].is_u64() && details["column"].is_u64(),
        "{details}"
    );

    let cases: Vec<(Request<Body>, StatusCode, &str)> = vec![
        (
            Request::get("/fleets/test/sparql")
                .header(header::AUTHORIZATION, format!("Bearer {READER}"))
                .body(Body::empty())
                .expect("request"),
            StatusCode::BAD_REQUEST,
            "bad_request",
        ),
        (
            Request::get("/fleets/test/sparql?query=ASK%7B%7D&query=ASK%7B%7D")
                .header(header::AUTHORIZATION, format!("Bearer {READER}"))
                .body(Body::empty())
                .expect("request"),
            StatusCode::BAD_REQUEST,
            "bad_request",
        ),
        // Unknown parameters are ignored, but not those that would change
        // the meaning: another operation's, or turning inferences off.
        (
            Request::get("/fleets/test/sparql?query=ASK%7B%7D&using-graph-uri=http%3A%2F%2Fx%2Fg")
                .header(header::AUTHORIZATION, format!("Bearer {READER}"))
                .body(Body::empty())
                .expect("request"),
            StatusCode::BAD_REQUEST,
            "bad_request",
        ),
        (
            Request::get("/fleets/test/sparql?query=ASK%7B%7D&reasoning=false")
                .header(header::AUTHORIZATION, format!("Bearer {READER}"))
                .body(Body::empty())
                .expect("request"),
            StatusCode::BAD_REQUEST,
            "bad_request",
        ),
        (
            Request::get("/fleets/test/sparql?query=ASK%7B%7D&timeout=soon")
                .header(header::AUTHORIZATION, format!("Bearer {READER}"))
                .body(Body::empty())
                .expect("request"),
            StatusCode::BAD_REQUEST,
            "bad_request",
        ),
        (
            Request::get("/fleets/test/sparql?query=ASK%7B%7D&timeout=1&timeout=2")
                .header(header::AUTHORIZATION, format!("Bearer {READER}"))
                .body(Body::empty())
                .expect("request"),
            StatusCode::BAD_REQUEST,
            "bad_request",
        ),
        (
            Request::post("/fleets/test/update?default-graph-uri=http%3A%2F%2Fx%2Fg")
                .header(header::AUTHORIZATION, format!("Bearer {OPERATOR}"))
                .header(header::CONTENT_TYPE, "application/sparql-update")
                .body(Body::from("CLEAR ALL"))
                .expect("request"),
            StatusCode::BAD_REQUEST,
            "bad_request",
        ),
        (
            Request::post("/fleets/test/sparql")
                .header(header::AUTHORIZATION, format!("Bearer {READER}"))
                .body(Body::from("ASK {}"))
                .expect("request"),
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            "unsupported_media_type",
        ),
        (
            Request::post("/fleets/test/sparql")
                .header(header::AUTHORIZATION, format!("Bearer {READER}"))
                .header(header::CONTENT_TYPE, "text/plain")
                .body(Body::from("ASK {}"))
                .expect("request"),
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            "unsupported_media_type",
        ),
        (
            Request::get("/fleets/test/sparql?query=ASK%7B%7D")
                .body(Body::empty())
                .expect("request"),
            StatusCode::UNAUTHORIZED,
            "unauthorized",
        ),
        (
            Request::get("/fleets/test/sparql?query=ASK%7B%7D")
                .header(header::AUTHORIZATION, format!("Bearer {OTHER_FLEET}"))
                .body(Body::empty())
                .expect("request"),
            StatusCode::FORBIDDEN,
            "forbidden",
        ),
        (
            Request::post("/fleets/test/update")
                .header(header::AUTHORIZATION, format!("Bearer {READER}"))
                .header(header::CONTENT_TYPE, "application/sparql-update")
                .body(Body::from("CLEAR ALL"))
                .expect("request"),
            StatusCode::FORBIDDEN,
            "forbidden",
        ),
        (
            Request::post("/fleets/test/update")
                .header(header::AUTHORIZATION, format!("Bearer {ROBOT}"))
                .header(header::CONTENT_TYPE, "application/sparql-update")
                .body(Body::from("CLEAR ALL"))
                .expect("request"),
            StatusCode::FORBIDDEN,
            "forbidden",
        ),
        (
            Request::get("/fleets/test/update?update=CLEAR%20ALL")
                .header(header::AUTHORIZATION, format!("Bearer {OPERATOR}"))
                .body(Body::empty())
                .expect("request"),
            StatusCode::BAD_REQUEST,
            "bad_request",
        ),
        (
            Request::post("/fleets/test/update")
                .header(header::AUTHORIZATION, format!("Bearer {OPERATOR}"))
                .header(
                    header::CONTENT_TYPE,
                    "application/sparql-update; charset=UTF-16",
                )
                .body(Body::from("CLEAR ALL"))
                .expect("request"),
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            "unsupported_media_type",
        ),
    ];
    for (request, status, code) in cases {
        let what = format!("{} {}", request.method(), request.uri());
        let reply = hub.send(request).await;
        assert_eq!(reply.status, status, "{what}: {reply:?}");
        assert_eq!(reply.error_code(), code, "{what}");
    }
    assert_eq!(hub.head(), head, "a rejected request changed main");
}

/// One request and what must come back: status, a media type prefix and a
/// body fragment.
async fn expect(hub: &TestHub, what: &str, request: Request<Body>, mime: &str, needle: &str) {
    let reply = hub.send(request).await;
    assert_eq!(reply.status, StatusCode::OK, "{what}: {reply:?}");
    assert!(
        reply.content_type.starts_with(mime),
        "{what}: {} is not {mime}",
        reply.content_type
    );
    assert!(reply.body.contains(needle), "{what}: {}", reply.body);
}

#[tokio::test]
async fn vendor_format_parameters_override_accept_and_unknown_ones_are_ignored() {
    let hub = TestHub::new(SparqlLimits::default());
    hub.put_ontology("a", "<http://x/s> <http://x/p> \"v\" .")
        .await;
    let select = encode("SELECT ?s ?o WHERE { ?s <http://x/p> ?o }");
    let construct = encode("CONSTRUCT { ?s <http://x/q> ?o } WHERE { ?s <http://x/p> ?o }");
    // (query, extra parameters, Accept, media type, body fragment).
    let cases: &[(&str, &str, &str, &str, &str)] = &[
        // SPARQLWrapper's JSON: all three parameters and a list in Accept.
        (
            &select,
            "format=json&output=json&results=json",
            "application/sparql-results+json,application/json,text/javascript,application/javascript",
            "application/sparql-results+json",
            "\"bindings\"",
        ),
        // The parameter wins over the header, as in Fuseki.
        (
            &select,
            "output=xml",
            "application/sparql-results+json",
            "application/sparql-results+xml",
            "<sparql",
        ),
        (&select, "format=csv", "", "text/csv", "s,o"),
        // SPARQLWrapper's TSV: the short name and the media type.
        (
            &select,
            "format=tsv&format=text%2Ftab-separated-values",
            "text/tab-separated-values",
            "text/tab-separated-values",
            "?s\t?o",
        ),
        (
            &select,
            "results=application%2Fsparql-results%2Bxml",
            "",
            "application/sparql-results+xml",
            "<sparql",
        ),
        (
            &encode("ASK { ?s ?p ?o }"),
            "format=xml&colour=red&debug=on&should-sponge=",
            "*/*",
            "application/sparql-results+xml",
            "<boolean>true</boolean>",
        ),
        (
            &construct,
            "format=json-ld&format=application%2Fld%2Bjson",
            "application/ld+json,application/x-json+ld",
            "application/ld+json",
            "http://x/q",
        ),
        (
            &construct,
            "format=xml",
            "application/rdf+xml",
            "application/rdf+xml",
            "rdf:RDF",
        ),
        (
            &construct,
            "format=nt",
            "",
            "application/n-triples",
            "<http://x/q>",
        ),
        (
            &construct,
            "output=n3",
            "*/*",
            "text/turtle",
            "<http://x/q>",
        ),
        // A value the hub cannot write for the query form: Accept decides.
        (
            &construct,
            "format=csv",
            "application/n-triples",
            "application/n-triples",
            "<http://x/q>",
        ),
    ];
    for (query, extra, accept, mime, needle) in cases {
        let what = format!("GET {extra} as {accept:?}");
        let request = Request::get(format!("/fleets/test/sparql?query={query}&{extra}"))
            .header(header::AUTHORIZATION, format!("Bearer {READER}"))
            .header(header::ACCEPT, *accept)
            .body(Body::empty())
            .expect("request");
        expect(&hub, &what, request, mime, needle).await;
    }
    // A form POST, as SPARQLWrapper sends with setMethod(POST), and a
    // direct POST with the parameters in the URL.
    let form = Request::post("/fleets/test/sparql")
        .header(header::AUTHORIZATION, format!("Bearer {READER}"))
        .header(header::CONTENT_TYPE, "application/x-www-form-urlencoded")
        .header(header::ACCEPT, "application/sparql-results+xml")
        .body(Body::from(format!(
            "query={select}&format=xml&output=xml&results=xml&timeout=20"
        )))
        .expect("request");
    expect(
        &hub,
        "form POST",
        form,
        "application/sparql-results+xml",
        "<sparql",
    )
    .await;
    let direct = Request::post("/fleets/test/sparql?format=csv&timeout=5000ms")
        .header(header::AUTHORIZATION, format!("Bearer {READER}"))
        .header(header::CONTENT_TYPE, "application/sparql-query")
        .body(Body::from("SELECT ?s ?o WHERE { ?s <http://x/p> ?o }"))
        .expect("request");
    expect(&hub, "direct POST", direct, "text/csv", "s,o").await;
}

#[tokio::test]
async fn the_common_prefixes_are_predeclared_for_queries_and_updates() {
    let hub = TestHub::new(SparqlLimits::default());
    let reply = hub
        .query(READER, "ASK { ?class rdfs:subClassOf ?super }", ask_json())
        .await;
    assert_eq!(reply.status, StatusCode::OK, "{reply:?}");
    let update = format!(
        "INSERT DATA {{ GRAPH <{BASE}ontology/extra> {{ kb:Gadget rdfs:subClassOf owl:Thing ; rdfs:label \"gadget\"^^xsd:string }} }}"
    );
    let reply = hub.update(OPERATOR, &update).await;
    assert_eq!(reply.status, StatusCode::OK, "{reply:?}");
    let reply = hub
        .query(
            READER,
            "ASK { kb:Gadget rdfs:subClassOf owl:Thing }",
            ask_json(),
        )
        .await;
    assert!(reply.boolean(), "{reply:?}");
    // A query's own PREFIX still wins.
    let reply = hub
        .query(
            READER,
            "PREFIX kb: <http://elsewhere/> ASK { kb:Gadget ?p ?o }",
            ask_json(),
        )
        .await;
    assert!(!reply.boolean(), "{reply:?}");
}

/// An item of `n` triples, enough for a cross join to run away.
fn many_triples(n: usize) -> String {
    (0..n)
        .map(|i| format!("<http://x/s{i}> <http://x/p> {i} .\n"))
        .collect()
}

#[tokio::test]
async fn runaway_queries_and_updates_stop_at_the_time_limit_and_change_nothing() {
    let hub = TestHub::new(SparqlLimits {
        query_timeout: Duration::from_millis(500),
        max_results: 100_000,
        ..SparqlLimits::DEFAULT
    });
    hub.put_ontology("big", &many_triples(2000)).await;
    let head = hub.head();
    let runaway = "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i }";
    let reply = hub.query(READER, runaway, ask_json()).await;
    assert_eq!(reply.status, StatusCode::SERVICE_UNAVAILABLE, "{reply:?}");
    assert_eq!(reply.error_code(), "query_timeout");

    let update = format!(
        "INSERT {{ GRAPH <{BASE}ontology/big> {{ ?a <http://x/q> ?i }} }} WHERE {{ ?a ?b ?c . ?d ?e ?f . ?g ?h ?i }}"
    );
    let reply = hub.update(OPERATOR, &update).await;
    assert_eq!(reply.status, StatusCode::SERVICE_UNAVAILABLE, "{reply:?}");
    assert_eq!(reply.error_code(), "query_timeout");
    assert_eq!(hub.head(), head, "a timed-out update changed main");

    // A request may ask for less time than the hub allows, never more.
    // (The spellings of `timeout` are unit-tested in sparql::protocol.)
    for (timeout, seconds) in [("200ms", 0.2), ("100", 0.5)] {
        let reply = hub
            .query_get(
                READER,
                &format!("query={}&timeout={timeout}", encode(runaway)),
                ask_json(),
            )
            .await;
        assert_eq!(
            reply.status,
            StatusCode::SERVICE_UNAVAILABLE,
            "{timeout}: {reply:?}"
        );
        assert_eq!(reply.error_code(), "query_timeout");
        assert_eq!(
            reply.json()["details"][0]["query_timeout_seconds"].as_f64(),
            Some(seconds),
            "timeout={timeout}: {reply:?}"
        );
    }

    // The hub still answers, and nothing of the update is visible.
    let after = hub
        .query(READER, "ASK { ?a <http://x/q> ?i }", ask_json())
        .await;
    assert!(!after.boolean(), "{after:?}");
}

#[tokio::test]
async fn results_over_the_size_limit_are_refused_not_truncated() {
    let hub = TestHub::new(SparqlLimits {
        query_timeout: Duration::from_secs(30),
        max_results: 10,
        ..SparqlLimits::DEFAULT
    });
    hub.put_ontology("big", &many_triples(50)).await;
    let cases: &[(&str, StatusCode)] = &[
        (
            "SELECT * WHERE { ?s <http://x/p> ?o }",
            StatusCode::BAD_REQUEST,
        ),
        (
            "CONSTRUCT WHERE { ?s <http://x/p> ?o }",
            StatusCode::BAD_REQUEST,
        ),
        (
            "SELECT * WHERE { ?s <http://x/p> ?o } LIMIT 10",
            StatusCode::OK,
        ),
        (
            "SELECT (COUNT(*) AS ?n) WHERE { ?s <http://x/p> ?o }",
            StatusCode::OK,
        ),
    ];
    for (query, status) in cases {
        let reply = hub.query(READER, query, ask_json()).await;
        assert_eq!(reply.status, *status, "{query}: {reply:?}");
        if *status == StatusCode::BAD_REQUEST {
            assert_eq!(reply.error_code(), "bad_request");
            assert_eq!(reply.json()["details"][0]["max_results"], 10);
        }
    }
}

#[tokio::test]
async fn an_update_is_one_commit_over_every_item_it_touches() {
    let hub = TestHub::new(SparqlLimits::default());
    hub.put_ontology("a", "<http://x/s> <http://x/p> 1 .").await;
    hub.put_ontology("b", "<http://x/t> <http://x/p> 2 .").await;
    let before = hub.head();
    let update = format!(
        "PREFIX x: <http://x/>
         DELETE {{ GRAPH ?g {{ ?s x:p ?v }} }}
         INSERT {{ GRAPH ?g {{ ?s x:p ?w }} }}
         WHERE {{ GRAPH ?g {{ ?s x:p ?v }} BIND(?v * 10 AS ?w) }} ;
         INSERT DATA {{ GRAPH <{BASE}ontology/c> {{ x:u x:p 3 . x:u x:q [ x:r 4 ] }} }}"
    );
    let reply = hub.update(OPERATOR, &update).await;
    assert_eq!(reply.status, StatusCode::OK, "{reply:?}");
    let outcome = reply.json();
    assert_eq!(
        outcome["items"],
        serde_json::json!(["ontology/a", "ontology/b", "ontology/c"])
    );
    let head = hub.head();
    assert_eq!(outcome["head"], head.as_str());
    let fleet = &hub.state.fleets.get("test").expect("test fleet");
    let log = fleet.log(2).expect("log");
    assert_eq!(log[0].id, head);
    assert_eq!(
        log[0].parents,
        vec![before.clone()],
        "one commit on top of the old head"
    );

    let values = hub
        .query(
            READER,
            "SELECT ?v WHERE { ?s <http://x/p> ?v } ORDER BY ?v",
            ask_json(),
        )
        .await;
    let got: Vec<String> = values
        .bindings()
        .iter()
        .map(|b| b["v"]["value"].as_str().unwrap_or("").to_owned())
        .collect();
    assert_eq!(got, ["3", "10", "20"]);
    // The blank node was skolemized on commit.
    let skolem = hub
        .query(
            READER,
            &format!("ASK {{ <http://x/u> <http://x/q> ?b FILTER(STRSTARTS(STR(?b), \"{BASE}.well-known/genid/\")) }}"),
            ask_json(),
        )
        .await;
    assert!(skolem.boolean(), "{skolem:?}");

    // An update that changes nothing makes no commit.
    let noop = hub
        .update(
            OPERATOR,
            &format!(
                "DELETE DATA {{ GRAPH <{BASE}ontology/a> {{ <http://x/nope> <http://x/p> 0 }} }}"
            ),
        )
        .await;
    assert_eq!(noop.status, StatusCode::OK, "{noop:?}");
    assert_eq!(noop.json()["changed"], false);
    assert_eq!(hub.head(), head);

    // CLEAR GRAPH deletes the item.
    let clear = hub
        .update(OPERATOR, &format!("CLEAR GRAPH <{BASE}ontology/c>"))
        .await;
    assert_eq!(clear.status, StatusCode::OK, "{clear:?}");
    let gone = hub
        .store("GET", READER, &format!("{BASE}ontology/c"), None)
        .await;
    assert_eq!(gone.status, StatusCode::NOT_FOUND);
}

#[tokio::test]
async fn refused_updates_change_nothing() {
    let hub = TestHub::new(SparqlLimits::default());
    hub.put_ontology("a", "<http://x/s> <http://x/p> 1 .").await;
    let head = hub.head();
    let cases: &[(String, StatusCode, &str)] = &[
        (
            "INSERT DATA { <http://x/s> <http://x/p> 2 }".into(),
            StatusCode::BAD_REQUEST,
            "bad_request",
        ),
        (
            format!("INSERT DATA {{ GRAPH <{BASE}inferred> {{ <http://x/s> <http://x/p> 2 }} }}"),
            StatusCode::BAD_REQUEST,
            "bad_request",
        ),
        (
            "INSERT DATA { GRAPH <http://elsewhere/g> { <http://x/s> <http://x/p> 2 } }".into(),
            StatusCode::BAD_REQUEST,
            "bad_request",
        ),
        (
            "DELETE { ?s ?p ?o } WHERE { ?s ?p ?o }".into(),
            StatusCode::BAD_REQUEST,
            "bad_request",
        ),
        (
            "LOAD <http://example.org/data.ttl>".into(),
            StatusCode::BAD_REQUEST,
            "bad_request",
        ),
        (
            "CLEAR DEFAULT".into(),
            StatusCode::BAD_REQUEST,
            "bad_request",
        ),
        (
            format!("CLEAR GRAPH <{BASE}ontology/missing>"),
            StatusCode::NOT_FOUND,
            "not_found",
        ),
        (
            format!(
                "INSERT DATA {{ GRAPH <{BASE}ontology/a> {{ <http://x/s> <http://x/p> 2 }} }} ; INSERT DATA {{ GRAPH <{BASE}live/robot-1> {{ <http://x/s> <http://x/p> 3 }} }}"
            ),
            StatusCode::BAD_REQUEST,
            "bad_request",
        ),
        (
            format!(
                "INSERT {{ GRAPH ?g {{ <http://x/s> <http://x/p> 9 }} }} WHERE {{ BIND(<{BASE}inferred> AS ?g) }}"
            ),
            StatusCode::BAD_REQUEST,
            "bad_request",
        ),
        (
            "INSERT DATA { GRAPH <x> { <http://x/s> <http://x/p> 2 } ".into(),
            StatusCode::BAD_REQUEST,
            "parse_error",
        ),
    ];
    for (update, status, code) in cases {
        let reply = hub.update(OPERATOR, update).await;
        assert_eq!(reply.status, *status, "{update}: {reply:?}");
        assert_eq!(reply.error_code(), *code, "{update}");
        assert_eq!(hub.head(), head, "{update} changed main");
    }
    let unchanged = hub
        .query(READER, "SELECT * WHERE { ?s <http://x/p> ?o }", ask_json())
        .await;
    assert_eq!(unchanged.bindings().len(), 1);
}

#[tokio::test]
async fn updates_validate_the_items_they_touch_like_a_push() {
    use fleetkb_core::canonical::CanonicalGraph;
    use fleetkb_core::ids::ItemKind;
    let hub = TestHub::new(SparqlLimits::default());
    let head = hub.head();
    // An experience with no skill, robot, participant, outcome or time.
    let triples = "<http://x/e> <http://www.w3.org/1999/02/22-rdf-syntax-ns#type> <https://w3id.org/fleetkb#Situation> .";
    let graph = CanonicalGraph::parse(
        triples.as_bytes(),
        fleetkb_core::rdf_input::RdfSyntax::NTriples,
        &format!("{BASE}.well-known/genid/"),
    )
    .expect("valid N-Triples");
    let invalid = !fleetkb_core::validate::validate_item(ItemKind::Experiences, &graph).is_empty();
    let reply = hub
        .update(
            OPERATOR,
            &format!("INSERT DATA {{ GRAPH <{BASE}experiences/e1> {{ {triples} }} }}"),
        )
        .await;
    if invalid {
        assert_eq!(reply.status, StatusCode::UNPROCESSABLE_ENTITY, "{reply:?}");
        assert_eq!(reply.error_code(), "invalid_item");
        assert_eq!(hub.head(), head);
    } else {
        // The shapes are not in force in this build: the item is valid.
        assert_eq!(reply.status, StatusCode::OK, "{reply:?}");
    }
}

#[tokio::test]
async fn the_graph_store_reads_and_writes_item_graphs_as_commits() {
    let hub = TestHub::new(SparqlLimits::default());
    let graph = format!("{BASE}ontology/person");
    let ttl = "text/turtle; charset=utf-8";
    type Step<'a> = (&'a str, &'a str, Option<(&'a str, &'a str)>, StatusCode);
    let steps: Vec<Step> = vec![
        ("GET", READER, None, StatusCode::NOT_FOUND),
        (
            "PUT",
            OPERATOR,
            Some((ttl, "<http://x/p1> <http://x/name> \"A\" .")),
            StatusCode::CREATED,
        ),
        (
            "PUT",
            OPERATOR,
            Some((ttl, "<http://x/p1> <http://x/name> \"B\" .")),
            StatusCode::OK,
        ),
        (
            "POST",
            OPERATOR,
            Some((
                "application/n-triples",
                "<http://x/p1> <http://x/age> \"3\" .\n",
            )),
            StatusCode::OK,
        ),
        ("GET", READER, None, StatusCode::OK),
        ("HEAD", READER, None, StatusCode::OK),
        (
            "PUT",
            READER,
            Some((ttl, "<http://x/p1> <http://x/name> \"C\" .")),
            StatusCode::FORBIDDEN,
        ),
        (
            "PUT",
            ROBOT,
            Some((ttl, "<http://x/p1> <http://x/name> \"C\" .")),
            StatusCode::FORBIDDEN,
        ),
        (
            "PUT",
            OPERATOR,
            Some(("text/turtle", "<http://x/p1> <http://x/name> \"C\" ")),
            StatusCode::BAD_REQUEST,
        ),
        (
            "POST",
            OPERATOR,
            Some(("multipart/form-data; boundary=x", "--x--")),
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
        ),
        ("DELETE", OPERATOR, None, StatusCode::OK),
        ("GET", READER, None, StatusCode::NOT_FOUND),
        ("DELETE", OPERATOR, None, StatusCode::NOT_FOUND),
    ];
    for (n, (method, token, body, status)) in steps.into_iter().enumerate() {
        let reply = hub.store(method, token, &graph, body).await;
        assert_eq!(reply.status, status, "step {n}: {method}: {reply:?}");
        if n == 4 {
            assert!(reply.content_type.starts_with("text/turtle"), "{reply:?}");
            assert!(
                reply.body.contains("\"B\"") && reply.body.contains("\"3\""),
                "{}",
                reply.body
            );
            assert!(!reply.body.contains("\"A\""));
        }
    }
    let log = hub
        .state
        .fleets
        .get("test")
        .expect("test fleet")
        .log(10)
        .expect("log");
    let messages: Vec<&str> = log.iter().map(|e| e.message.as_str()).collect();
    assert!(
        messages
            .iter()
            .filter(|m| m.starts_with("graph store"))
            .count()
            == 4,
        "PUT, PUT, POST and DELETE are one commit each: {messages:?}"
    );

    for (target, status) in [
        (
            "/fleets/test/store?default".to_owned(),
            StatusCode::BAD_REQUEST,
        ),
        (
            format!("/fleets/test/store?graph={}", encode("http://elsewhere/g")),
            StatusCode::BAD_REQUEST,
        ),
        (
            format!(
                "/fleets/test/store?graph={}",
                encode(&format!("{BASE}inferred"))
            ),
            StatusCode::BAD_REQUEST,
        ),
        ("/fleets/test/store".to_owned(), StatusCode::BAD_REQUEST),
    ] {
        let reply = hub
            .send(
                Request::put(target.as_str())
                    .header(header::AUTHORIZATION, format!("Bearer {OPERATOR}"))
                    .header(header::CONTENT_TYPE, "text/turtle")
                    .body(Body::from("<http://x/a> <http://x/b> <http://x/c> ."))
                    .expect("request"),
            )
            .await;
        assert_eq!(reply.status, status, "{target}: {reply:?}");
        assert_eq!(reply.error_code(), "bad_request");
    }
}

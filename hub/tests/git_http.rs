//! SPEC section 12, first point: the hub serves each fleet's repository
//! over git's smart HTTP protocol at `/fleets/{fleet}/git`, read only, with
//! the fleet's tokens. Driven by stock `git` (clone, fetch, credentials) and
//! by libgit2 (git2's fetch with a header), against the real hub on
//! loopback; what is refused is refused with a reason.

mod common;

use common::*;
use fleetkb_hub::connections::ConnLimits;
use fleetkb_hub::sparql::SparqlLimits;
use std::path::Path;

async fn head_of(c: &reqwest::Client, base: &str) -> String {
    let v: serde_json::Value = c
        .get(format!("{base}/fleets/lab"))
        .bearer_auth("tok-r1")
        .send()
        .await
        .expect("fleet")
        .json()
        .await
        .expect("fleet json");
    v["head"].as_str().expect("head").to_owned()
}

async fn push(c: &reqwest::Client, base: &str, n: usize) -> String {
    let head = head_of(c, base).await;
    let item = format!("experiences/git-{n}");
    let body = patch_text(&format!("urn:git:{n}"), &head, create(&item, &item));
    let r = c
        .post(format!("{base}/fleets/lab/changes"))
        .bearer_auth("tok-r1")
        .header("content-type", "application/rdf-patch")
        .body(body)
        .send()
        .await
        .expect("push");
    assert_eq!(
        r.status(),
        201,
        "push {n}: {}",
        r.text().await.unwrap_or_default()
    );
    head_of(c, base).await
}

/// `git` with no user or system configuration, the token as a header.
fn git_with_token(dir: &Path, token: &str, args: &[&str]) -> std::process::Output {
    let header = format!("http.extraHeader=Authorization: Bearer {token}");
    let mut all = vec!["-c", header.as_str()];
    all.extend_from_slice(args);
    git(dir, &all)
}

fn stdout(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stdout).trim().to_owned()
}

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn stock_git_clones_and_fetches_a_fleet_with_a_members_token_and_sees_main() {
    let hub = start(SparqlLimits::default(), ConnLimits::default()).await;
    let base = format!("http://{}", hub.addr);
    let c = reqwest::Client::new();
    let first = push(&c, &base, 1).await;
    let work = tempfile::tempdir().expect("temp dir");
    let url = format!("{base}/fleets/lab/git");

    // A reader may clone; main is the hub's main, item files included.
    let o = git_with_token(
        work.path(),
        "tok-viewer",
        &["clone", "--bare", &url, "lab.git"],
    );
    assert!(o.status.success(), "clone: {}", stderr(&o));
    let clone = work.path().join("lab.git");
    assert_eq!(stdout(&git(&clone, &["rev-parse", "main"])), first);
    let files = stdout(&git(&clone, &["ls-tree", "-r", "--name-only", "main"]));
    assert!(
        files
            .lines()
            .any(|l| l.starts_with("experiences/") && l.ends_with("/git-1.nt")),
        "the pushed item is in the clone's tree:\n{files}"
    );
    assert!(
        git(&clone, &["fsck", "--strict"]).status.success(),
        "the clone is sound"
    );

    // A later push arrives with `git fetch` (protocol v2, then v0).
    let second = push(&c, &base, 2).await;
    for protocol in ["protocol.version=2", "protocol.version=0"] {
        let o = git_with_token(
            &clone,
            "tok-viewer",
            &["-c", protocol, "fetch", &url, "+refs/heads/*:refs/heads/*"],
        );
        assert!(o.status.success(), "fetch with {protocol}: {}", stderr(&o));
        assert_eq!(stdout(&git(&clone, &["rev-parse", "main"])), second);
    }
    let _ = hub.stop;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn git_credentials_with_the_token_as_password_are_asked_for_and_accepted() {
    let hub = start(SparqlLimits::default(), ConnLimits::default()).await;
    let base = format!("http://{}", hub.addr);
    let work = tempfile::tempdir().expect("temp dir");
    // What a credential helper answers after the hub's Basic challenge.
    let url = format!("http://robot:tok-r2@{}/fleets/lab/git", hub.addr);
    let o = git(work.path(), &["clone", "--bare", &url, "lab.git"]);
    assert!(
        o.status.success(),
        "clone with Basic credentials: {}",
        stderr(&o)
    );

    // Without a token: 401 and the challenge that makes git ask.
    let r = reqwest::get(format!(
        "{base}/fleets/lab/git/info/refs?service=git-upload-pack"
    ))
    .await
    .expect("info/refs");
    assert_eq!(r.status(), 401);
    let challenge = r.headers()["www-authenticate"].to_str().expect("ascii");
    assert!(challenge.starts_with("Basic realm="), "{challenge}");
    let _ = hub.stop;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn libgit2_fetches_with_a_bearer_header() {
    let hub = start(SparqlLimits::default(), ConnLimits::default()).await;
    let base = format!("http://{}", hub.addr);
    let c = reqwest::Client::new();
    let head = push(&c, &base, 1).await;
    let work = tempfile::tempdir().expect("temp dir");
    let url = format!("{base}/fleets/lab/git");
    let fetched = tokio::task::spawn_blocking(move || {
        let repo = git2::Repository::init_bare(work.path()).expect("init");
        let mut remote = repo.remote_anonymous(&url).expect("remote");
        let mut options = git2::FetchOptions::new();
        options.custom_headers(&["Authorization: Bearer tok-r1"]);
        remote
            .fetch(
                &["+refs/heads/main:refs/heads/main"],
                Some(&mut options),
                None,
            )
            .expect("libgit2 fetch");
        repo.refname_to_id("refs/heads/main")
            .expect("main")
            .to_string()
    })
    .await
    .expect("fetch task");
    assert_eq!(fetched, head);
    let _ = hub.stop;
}

/// Every refusal answers before git runs, with its status and a reason.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn pushes_other_fleets_tokens_and_the_dumb_protocol_are_refused_with_a_reason() {
    let hub = start(SparqlLimits::default(), ConnLimits::default()).await;
    let base = format!("http://{}", hub.addr);
    let c = reqwest::Client::new();
    let cases: &[(&str, &str, Option<&str>, u16, &str)] = &[
        (
            "GET",
            "/fleets/lab/git/info/refs?service=git-receive-pack",
            Some("tok-op"),
            403,
            "only writer",
        ),
        (
            "POST",
            "/fleets/lab/git/git-receive-pack",
            Some("tok-op"),
            403,
            "only writer",
        ),
        (
            "GET",
            "/fleets/lab/git/info/refs?service=git-upload-pack",
            Some("tok-x1"),
            403,
            "belongs to fleet other",
        ),
        (
            "GET",
            "/fleets/lab/git/info/refs?service=git-upload-pack",
            Some("tok-nobody"),
            401,
            "unknown token",
        ),
        (
            "GET",
            "/fleets/nope/git/info/refs?service=git-upload-pack",
            Some("tok-r1"),
            404,
            "no fleet",
        ),
        (
            "GET",
            "/fleets/lab/git/info/refs",
            Some("tok-r1"),
            400,
            "smart HTTP",
        ),
        (
            "GET",
            "/fleets/lab/git/info/refs?service=git-frobnicate",
            Some("tok-r1"),
            400,
            "unknown git service",
        ),
        (
            "GET",
            "/fleets/lab/git/HEAD",
            Some("tok-r1"),
            404,
            "smart HTTP protocol only",
        ),
    ];
    for (method, path, token, status, says) in cases {
        let mut request = c.request(method.parse().expect("method"), format!("{base}{path}"));
        if let Some(t) = token {
            request = request.bearer_auth(t);
        }
        let r = request.send().await.expect("request");
        assert_eq!(r.status().as_u16(), *status, "{method} {path}");
        let body = r.text().await.unwrap_or_default();
        assert!(body.contains(says), "{method} {path}: {body}");
    }
    // And stock git's push gets the hub's reason.
    let work = tempfile::tempdir().expect("temp dir");
    let url = format!("{base}/fleets/lab/git");
    let o = git_with_token(work.path(), "tok-op", &["clone", &url, "lab"]);
    assert!(o.status.success(), "clone: {}", stderr(&o));
    let lab = work.path().join("lab");
    let o = git_with_token(&lab, "tok-op", &["push", &url, "main:refs/heads/elsewhere"]);
    assert!(!o.status.success(), "a git push is refused");
    assert!(stderr(&o).contains("403"), "{}", stderr(&o));
    let _ = hub.stop;
}

//! The KB-API socket of `agent serve`, driven through the Rust side of the
//! same framing pykb uses: every malformed request gets an `error` answer
//! naming what is wrong and the connection goes on serving; events fire
//! through inference; the service holds the folder while it runs and
//! leaves every model fact on disk when it stops.

use fleetkb_agent::kb::{Kb, KbConfig, SystemClock};
use fleetkb_agent::service::{ClientError, Holder, KbApiClient, KbLock, Service, ServiceOptions};
use fleetkb_core::ids::{FleetId, MemberId};
use serde_json::{Value, json};
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

fn make_kb(dir: &Path) {
    let config = KbConfig::new(
        "http://127.0.0.1:1",
        FleetId::new("lab").expect("fleet id"),
        MemberId::new("pr2").expect("robot id"),
    );
    Kb::create(dir, &config).expect("a new KB");
}

fn start(dir: &Path) -> Service {
    let holder = Holder::serving();
    let lock = KbLock::acquire(dir, &holder).expect("the folder is free");
    let kb = Kb::open(dir, Arc::new(SystemClock)).expect("the KB opens");
    let options = ServiceOptions {
        kb_api: Some("127.0.0.1:0".into()),
        sync_every: None,
        max_request: 4096,
        frame_timeout: Duration::from_millis(300),
        ..ServiceOptions::default()
    };
    Service::start(kb, lock, options).expect("the service starts")
}

fn client(service: &Service) -> KbApiClient {
    KbApiClient::connect(service.kb_api_addr().expect("a socket")).expect("connects")
}

/// The `error` answer's exception and message.
fn refused(r: Result<Value, ClientError>) -> (String, String) {
    match r {
        Err(ClientError::Server { exception, message }) => (exception, message),
        other => panic!("expected an error answer, got {other:?}"),
    }
}

fn still_serves(c: &mut KbApiClient) {
    let v = c
        .call("exist", &[json!(["pr2 rdf:type Robot"])])
        .expect("exist answers");
    assert!(v.is_boolean(), "{v}");
}

#[test]
fn an_unknown_method_is_an_error_naming_it_and_the_connection_survives() {
    let dir = tempfile::tempdir().expect("temp dir");
    make_kb(dir.path());
    let s = start(dir.path());
    let mut c = client(&s);
    let (exception, message) = refused(c.call("fly", &[json!(1)]));
    assert_eq!(exception, "UnknownMethod");
    assert!(message.contains("\"fly\""), "{message}");
    let (exception, message) = refused(c.call("find", &[json!(42)]));
    assert_eq!(exception, "BadArgument");
    assert!(message.contains("patterns"), "{message}");
    still_serves(&mut c);
}

#[test]
fn a_bad_json_argument_is_an_error_naming_the_argument_and_the_connection_survives() {
    let dir = tempfile::tempdir().expect("temp dir");
    make_kb(dir.path());
    let s = start(dir.path());
    let mut c = client(&s);
    c.send_raw(b"find\n[\"?x rdf:type Human\"]\n[?x]\n#end#")
        .expect("sent");
    let (exception, message) = refused(c.answer());
    assert_eq!(exception, "BadArgument");
    assert!(message.contains("find: argument 2 (line 3)"), "{message}");
    still_serves(&mut c);
}

#[test]
fn a_request_without_end_is_an_error_once_it_waits_too_long_and_the_connection_survives() {
    let dir = tempfile::tempdir().expect("temp dir");
    make_kb(dir.path());
    let s = start(dir.path());
    let mut c = client(&s);
    c.send_raw(b"find\n[\"?x rdf:type Human\"]\n")
        .expect("sent");
    let (exception, message) = refused(c.answer());
    assert_eq!(exception, "FrameError");
    assert!(message.contains("without its end marker"), "{message}");
    still_serves(&mut c);
}

#[test]
fn a_huge_request_is_an_error_naming_the_limit_and_the_connection_survives() {
    let dir = tempfile::tempdir().expect("temp dir");
    make_kb(dir.path());
    let s = start(dir.path());
    let mut c = client(&s);
    let mut huge = b"add\n[\"".to_vec();
    huge.extend(std::iter::repeat_n(b'x', 100_000));
    huge.extend_from_slice(b"\"]\n#end#");
    c.send_raw(&huge).expect("sent");
    let (exception, message) = refused(c.answer());
    assert_eq!(exception, "FrameError");
    assert!(message.contains("longer than 4096 bytes"), "{message}");
    still_serves(&mut c);
}

#[test]
fn an_event_fires_through_inference_for_the_subscribed_model_only() {
    let dir = tempfile::tempdir().expect("temp dir");
    make_kb(dir.path());
    let s = start(dir.path());
    let mut c = client(&s);
    let mut other = client(&s);
    let id = c
        .call(
            "subscribe",
            &[json!(["?x rdf:type Tableware"]), json!(false), json!(null)],
        )
        .expect("subscribed");
    let id = id.as_str().expect("an event id").to_owned();
    // Tom's model does not fire the robot's subscription.
    other
        .call("add", &[json!(["cup1 rdf:type Mug"]), json!(["tom"])])
        .expect("added to tom");
    other
        .call("add", &[json!(["cup2 rdf:type Mug"])])
        .expect("added to myself");
    let (got, content) = c
        .next_event(Duration::from_secs(30))
        .expect("reads")
        .expect("an event");
    assert_eq!(got, id);
    assert_eq!(content, json!([{"x": "cup2"}]));
    assert_eq!(
        c.call(
            "find",
            &[
                json!(["?x rdf:type Tableware"]),
                json!(["?x"]),
                json!(["tom"])
            ]
        )
        .expect("find in tom"),
        json!([{"x": "cup1"}])
    );
}

#[test]
fn the_service_holds_the_folder_and_leaves_every_fact_on_disk_when_it_stops() {
    let dir = tempfile::tempdir().expect("temp dir");
    make_kb(dir.path());
    let s = start(dir.path());
    let refused = KbLock::acquire(
        dir.path(),
        &Holder {
            pid: 1,
            role: "cli".into(),
            listen: None,
            kb_api: None,
        },
    )
    .expect_err("the service holds the folder");
    assert!(
        refused
            .to_string()
            .contains(&format!("pid {}", std::process::id())),
        "{refused}"
    );
    let mut c = client(&s);
    c.call("add", &[json!(["tom isNear myself"]), json!(["tom"])])
        .expect("added");
    s.shutdown().expect("clean stop");
    let mut kb = Kb::open(dir.path(), Arc::new(SystemClock)).expect("the folder is free again");
    let tom = fleetkb_agent::kb::ModelId::new("tom").expect("model id");
    assert_eq!(kb.model_size(&tom).0, 1, "tom's fact survived the stop");
    let found = kb
        .find(
            &tom,
            &["x"],
            &["?x kb:isNear <https://kb.example.org/lab/pr2>"],
            &[],
        )
        .expect("find");
    assert_eq!(found.len(), 1, "{found:?}");
}

//! SPEC section 12, `fleetkb hub follow`: three real hubs on loopback, an
//! upstream, a read replica and a site hub, with robots pushing on the
//! upstream and on the site. The upstream is killed (SIGKILL) and restarted
//! mid-stream, and the link between the site and the upstream (a TCP
//! proxy this test owns) is cut and restored. Afterwards every
//! acknowledged push is on the upstream's main, and the replica's main is
//! the upstream's, commit for commit; the replica refuses writes naming
//! the upstream.

mod hub_support;

use hub_support::{HubProcess, request, start_hub_command, write_fleet};
use std::io::{Read, Write};
use std::net::{Shutdown, TcpListener, TcpStream};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// A TCP proxy that can be cut (every connection closed, new ones closed
/// at once) and restored, made to stall (new connections accepted and
/// held open, nothing ever sent on them), and pointed at another address.
struct Proxy {
    addr: String,
    target: Arc<Mutex<String>>,
    up: Arc<AtomicBool>,
    stalled: Arc<AtomicBool>,
    open: Arc<Mutex<Vec<TcpStream>>>,
}

impl Proxy {
    fn start(target: &str) -> Proxy {
        let listener = TcpListener::bind("127.0.0.1:0").expect("proxy binds");
        let addr = listener.local_addr().expect("addr").to_string();
        let proxy = Proxy {
            addr,
            target: Arc::new(Mutex::new(target.to_owned())),
            up: Arc::new(AtomicBool::new(true)),
            stalled: Arc::new(AtomicBool::new(false)),
            open: Arc::new(Mutex::new(Vec::new())),
        };
        let (target, up, stalled, open) = (
            Arc::clone(&proxy.target),
            Arc::clone(&proxy.up),
            Arc::clone(&proxy.stalled),
            Arc::clone(&proxy.open),
        );
        std::thread::spawn(move || {
            // Stalled connections, never answered nor closed.
            let mut held = Vec::new();
            for client in listener.incoming().flatten() {
                if !up.load(Ordering::SeqCst) {
                    let _ = client.shutdown(Shutdown::Both);
                    continue;
                }
                if stalled.load(Ordering::SeqCst) {
                    held.push(client);
                    continue;
                }
                let to = target.lock().expect("target").clone();
                let Ok(server) = TcpStream::connect(&to) else {
                    let _ = client.shutdown(Shutdown::Both);
                    continue;
                };
                let mut o = open.lock().expect("open");
                for s in [&client, &server] {
                    if let Ok(c) = s.try_clone() {
                        o.push(c);
                    }
                }
                for (mut from, mut to) in [
                    (
                        client.try_clone().expect("clone"),
                        server.try_clone().expect("clone"),
                    ),
                    (server, client),
                ] {
                    std::thread::spawn(move || {
                        let mut buf = [0u8; 16 * 1024];
                        while let Ok(n) = from.read(&mut buf) {
                            if n == 0 || to.write_all(&buf[..n]).is_err() {
                                break;
                            }
                        }
                        let _ = to.shutdown(Shutdown::Both);
                        let _ = from.shutdown(Shutdown::Both);
                    });
                }
            }
        });
        proxy
    }

    /// Closes every connection the proxy holds open.
    fn close_open(&self) {
        for s in self.open.lock().expect("open").drain(..) {
            let _ = s.shutdown(Shutdown::Both);
        }
    }

    fn cut(&self) {
        self.up.store(false, Ordering::SeqCst);
        self.close_open();
    }

    fn restore(&self) {
        self.up.store(true, Ordering::SeqCst);
    }

    /// From now on, connections are accepted and never answered; the
    /// open ones are closed (so the followers connect again, into it).
    fn stall(&self) {
        self.stalled.store(true, Ordering::SeqCst);
        self.close_open();
    }

    /// New connections are forwarded again (stalled ones stay stalled).
    fn unstall(&self) {
        self.stalled.store(false, Ordering::SeqCst);
    }

    fn point_at(&self, target: &str) {
        *self.target.lock().expect("target") = target.to_owned();
        // Connections to the old target are dead anyway.
        self.close_open();
    }
}

/// `hub serve`, or `hub follow {follow}` when `follow` is not empty.
fn start(data: &Path, fleets: &Path, follow: &[&str]) -> HubProcess {
    let mut command = vec!["hub", if follow.is_empty() { "serve" } else { "follow" }];
    command.extend_from_slice(follow);
    start_hub_command(&command, data, fleets, &["--reload-poll", "0"])
}

/// `hub follow --{mode} --upstream URL --fleet lab --token TOKEN {extra}`
/// with its data in `dir/{mode}`.
fn follower(
    dir: &Path,
    fleets: &Path,
    mode: &str,
    url: &str,
    token: &str,
    extra: &[&str],
) -> HubProcess {
    let flag = format!("--{mode}");
    let mut args = vec![
        flag.as_str(),
        "--upstream",
        url,
        "--fleet",
        "lab",
        "--token",
        token,
    ];
    args.extend_from_slice(extra);
    start(&dir.join(mode), fleets, &args)
}

/// The graph base of the `lab` fleet on the hub at `addr`.
fn graph_base(addr: &str) -> String {
    json(addr, "/fleets/lab").expect("summary")["graph_base"]
        .as_str()
        .expect("graph base")
        .to_owned()
}

fn json(addr: &str, path: &str) -> Option<serde_json::Value> {
    let a = request(addr, "GET", path, Some("tok-op"), &[], b"").ok()?;
    (a.status == 200).then(|| serde_json::from_str(&a.body).ok())?
}

fn head(addr: &str) -> Option<String> {
    json(addr, "/fleets/lab")?["head"]
        .as_str()
        .map(str::to_owned)
}

/// A new experience item `{name}` as an RDF Patch on the hub's head.
fn patch(graph_base: &str, name: &str, prev: &str) -> String {
    let g = format!("<{graph_base}experiences/{name}>");
    let s = format!("<http://example.org/{name}>");
    let kb = "https://w3id.org/fleetkb#";
    let lines = [
        format!("<http://www.w3.org/1999/02/22-rdf-syntax-ns#type> <{kb}Situation>"),
        format!("<{kb}skill> <{kb}grasp>"),
        "<{kb}performedBy> <http://example.org/robot>".replace("{kb}", kb),
        "<{kb}participant> <http://example.org/cup>".replace("{kb}", kb),
        format!("<{kb}outcome> <{kb}Success>"),
        "<http://www.w3.org/ns/prov#generatedAtTime> \"2023-11-14T22:13:20Z\"^^<http://www.w3.org/2001/XMLSchema#dateTime>".to_owned(),
    ];
    let mut text = format!("H id <urn:test:{name}> .\nH prev <urn:fleetkb:commit:{prev}> .\n");
    for l in lines {
        text.push_str(&format!("A {s} {l} {g} .\n"));
    }
    text
}

/// Pushes item `name` as `token` until the hub acknowledges it (a robot
/// retries the same patch id); false if it never did within the time.
fn push_until_acknowledged(
    addr: &dyn Fn() -> String,
    token: &str,
    graph_base: &str,
    name: &str,
) -> bool {
    let deadline = Instant::now() + Duration::from_secs(30);
    while Instant::now() < deadline {
        let a = addr();
        if let Some(h) = head(&a) {
            let body = patch(graph_base, name, &h);
            let headers = [("Content-Type", "application/rdf-patch")];
            if let Ok(r) = request(
                &a,
                "POST",
                "/fleets/lab/changes",
                Some(token),
                &headers,
                body.as_bytes(),
            ) && r.status == 201
            {
                return true;
            }
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    false
}

/// Polls `cond` until it holds or `secs` pass.
fn eventually(secs: u64, mut cond: impl FnMut() -> bool) -> bool {
    let deadline = Instant::now() + Duration::from_secs(secs);
    while Instant::now() < deadline {
        if cond() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    cond()
}

fn has_item(addr: &str, name: &str) -> bool {
    request(
        addr,
        "GET",
        &format!("/fleets/lab/items/experiences/{name}"),
        Some("tok-op"),
        &[],
        b"",
    )
    .is_ok_and(|a| a.status == 200)
}

#[test]
fn every_acknowledged_push_reaches_the_upstream_through_kills_and_cuts_and_the_replica_equals_it() {
    let dir = tempfile::tempdir().expect("temp dir");
    let fleets = dir.path().join("fleets");
    // r1 pushes to the upstream, r2 to the site, r4 is the site on the
    // upstream; op reads everywhere and is the replica's member there.
    write_fleet(&fleets, 4);
    let data_u = dir.path().join("upstream");
    let mut upstream = start(&data_u, &fleets, &[]);
    let graph_base = graph_base(&upstream.addr);
    let to_replica = Proxy::start(&upstream.addr);
    let to_site = Proxy::start(&upstream.addr);
    let url_r = format!("http://{}", to_replica.addr);
    let url_s = format!("http://{}", to_site.addr);
    let mut replica = follower(dir.path(), &fleets, "replica", &url_r, "tok-op", &[]);
    let mut site = follower(dir.path(), &fleets, "site", &url_s, "tok-r4", &[]);
    assert_eq!(
        head(&replica.addr),
        head(&upstream.addr),
        "the replica starts as a copy"
    );
    assert_eq!(
        head(&site.addr),
        head(&upstream.addr),
        "the site starts as a copy"
    );

    // The replica refuses a write, naming its upstream.
    let h = head(&replica.addr).expect("head");
    let r = request(
        &replica.addr,
        "POST",
        "/fleets/lab/changes",
        Some("tok-r1"),
        &[("Content-Type", "application/rdf-patch")],
        patch(&graph_base, "refused", &h).as_bytes(),
    )
    .expect("answer");
    assert_eq!(r.status, 421, "{}", r.body);
    let v: serde_json::Value = serde_json::from_str(&r.body).expect("json");
    assert_eq!(v["error"], "read_replica");
    assert_eq!(v["details"][0]["upstream"], url_r.as_str());

    let upstream_addr = Arc::new(Mutex::new(upstream.addr.clone()));
    let up = {
        let a = Arc::clone(&upstream_addr);
        move || a.lock().expect("addr").clone()
    };
    let site_addr = site.addr.clone();
    let at_site = move || site_addr.clone();
    let mut acknowledged_up = Vec::new();
    let mut acknowledged_site = Vec::new();
    let mut round = |phase: &str, n: usize, up_ok: bool| {
        for i in 0..n {
            let s = format!("site-{phase}-{i}");
            assert!(
                push_until_acknowledged(&at_site, "tok-r2", &graph_base, &s),
                "site push {s}"
            );
            acknowledged_site.push(s);
            if up_ok {
                let u = format!("up-{phase}-{i}");
                assert!(
                    push_until_acknowledged(&up, "tok-r1", &graph_base, &u),
                    "upstream push {u}"
                );
                acknowledged_up.push(u);
            }
        }
    };
    round("a", 10, true);

    // The upstream is killed mid-stream; the site keeps taking pushes.
    upstream.child.kill().expect("kill");
    upstream.child.wait().expect("reaped");
    round("b", 5, false);
    upstream = start(&data_u, &fleets, &[]);
    *upstream_addr.lock().expect("addr") = upstream.addr.clone();
    to_replica.point_at(&upstream.addr);
    to_site.point_at(&upstream.addr);
    round("c", 5, true);

    // The site's link is cut: both sides go on, the site catches up after.
    to_site.cut();
    round("d", 10, true);
    to_site.restore();
    round("e", 5, true);

    let u = upstream.addr.clone();
    let missing = |names: &[String]| -> Vec<String> {
        names.iter().filter(|n| !has_item(&u, n)).cloned().collect()
    };
    assert!(
        eventually(60, || missing(&acknowledged_site).is_empty()
            && missing(&acknowledged_up).is_empty()),
        "acknowledged pushes missing upstream: {:?} {:?}",
        missing(&acknowledged_site),
        missing(&acknowledged_up)
    );
    let conflicts = json(&u, "/fleets/lab/conflicts?state=all").expect("conflicts");
    assert_eq!(
        conflicts.as_array().map(Vec::len),
        Some(0),
        "distinct items never clash: {conflicts}"
    );
    assert!(
        eventually(30, || head(&replica.addr).is_some()
            && head(&replica.addr) == head(&u)),
        "the replica's main {:?} is the upstream's {:?}",
        head(&replica.addr),
        head(&u)
    );
    // And the site sees the upstream robot's pushes.
    assert!(
        eventually(30, || acknowledged_up
            .iter()
            .all(|n| has_item(&site.addr, n))),
        "the site has merged the upstream's main back"
    );
    for p in [&mut upstream, &mut replica, &mut site] {
        let _ = p.child.kill();
        let _ = p.child.wait();
    }
}

/// A patch that moves item `name`'s functional `kb:skill` from `old` to `new`.
fn skill_change(
    graph_base: &str,
    name: &str,
    id: &str,
    prev: &str,
    old: &str,
    new: &str,
) -> String {
    let g = format!("<{graph_base}experiences/{name}>");
    let s = format!("<http://example.org/{name}>");
    let kb = "https://w3id.org/fleetkb#";
    format!(
        "H id <urn:test:{id}> .\nH prev <urn:fleetkb:commit:{prev}> .\nD {s} <{kb}skill> <{kb}{old}> {g} .\nA {s} <{kb}skill> <{kb}{new}> {g} .\n"
    )
}

fn open_conflicts(addr: &str) -> usize {
    json(addr, "/fleets/lab/conflicts")
        .and_then(|v| v.as_array().map(Vec::len))
        .unwrap_or(0)
}

#[test]
fn a_clash_made_while_the_site_was_cut_off_is_a_conflict_upstream_and_at_the_site_until_resolved_upstream()
 {
    let dir = tempfile::tempdir().expect("temp dir");
    let fleets = dir.path().join("fleets");
    write_fleet(&fleets, 4);
    let upstream = start(&dir.path().join("upstream"), &fleets, &[]);
    let graph_base = graph_base(&upstream.addr);
    let link = Proxy::start(&upstream.addr);
    let url = format!("http://{}", link.addr);
    let site = follower(dir.path(), &fleets, "site", &url, "tok-r4", &[]);
    let up = upstream.addr.clone();
    assert!(push_until_acknowledged(
        &|| up.clone(),
        "tok-r1",
        &graph_base,
        "shared"
    ));
    assert!(
        eventually(30, || has_item(&site.addr, "shared")),
        "the site merged the new item"
    );

    link.cut();
    let headers = [("Content-Type", "application/rdf-patch")];
    for (addr, token, id, new) in [
        (&upstream.addr, "tok-r1", "up-pour", "pour"),
        (&site.addr, "tok-r2", "site-wipe", "wipe"),
    ] {
        let body = skill_change(
            &graph_base,
            "shared",
            id,
            &head(addr).expect("head"),
            "grasp",
            new,
        );
        let r = request(
            addr,
            "POST",
            "/fleets/lab/changes",
            Some(token),
            &headers,
            body.as_bytes(),
        )
        .expect("push");
        assert_eq!(r.status, 201, "{}", r.body);
    }
    link.restore();
    assert!(
        eventually(30, || open_conflicts(&upstream.addr) == 1
            && open_conflicts(&site.addr) == 1),
        "one open conflict on each hub: upstream {}, site {}",
        open_conflicts(&upstream.addr),
        open_conflicts(&site.addr)
    );

    // Resolved upstream (the site's side), the clash closes at the site
    // too, and both hubs hold the same item.
    let open = json(&upstream.addr, "/fleets/lab/conflicts").expect("conflicts");
    let id = open[0]["id"].as_str().expect("conflict id");
    let r = request(
        &upstream.addr,
        "POST",
        &format!("/fleets/lab/conflicts/{id}/resolve"),
        Some("tok-op"),
        &[("Content-Type", "application/json")],
        br#"{"take": "theirs"}"#,
    )
    .expect("resolve");
    assert_eq!(r.status, 200, "{}", r.body);
    let item = |addr: &str| {
        request(
            addr,
            "GET",
            "/fleets/lab/items/experiences/shared",
            Some("tok-op"),
            &[("Accept", "application/n-triples")],
            b"",
        )
        .ok()
        .map(|a| a.body)
    };
    assert!(
        eventually(30, || open_conflicts(&site.addr) == 0
            && item(&site.addr) == item(&upstream.addr)),
        "the site's conflict closed with the upstream's resolution: {} open, site {:?}, upstream {:?}",
        open_conflicts(&site.addr),
        item(&site.addr),
        item(&upstream.addr)
    );
    assert!(
        item(&upstream.addr).is_some_and(|t| t.contains("wipe")),
        "the upstream took the site's side: {:?}",
        item(&upstream.addr)
    );
    assert_eq!(open_conflicts(&upstream.addr), 0);
    for mut p in [upstream, site] {
        let _ = p.child.kill();
        let _ = p.child.wait();
    }
}

#[test]
fn a_stalled_upstream_does_not_hang_the_replica_which_catches_up_once_it_answers() {
    let dir = tempfile::tempdir().expect("temp dir");
    let fleets = dir.path().join("fleets");
    write_fleet(&fleets, 4);
    let upstream = start(&dir.path().join("upstream"), &fleets, &[]);
    let graph_base = graph_base(&upstream.addr);
    let link = Proxy::start(&upstream.addr);
    let url = format!("http://{}", link.addr);
    let replica = follower(
        dir.path(),
        &fleets,
        "replica",
        &url,
        "tok-op",
        &["--timeout", "2"],
    );
    let up = upstream.addr.clone();
    let at_up = move || up.clone();
    link.stall();
    // Pushed while every connection to the upstream stalls: the
    // replica's fetches hang on the stalled link until they time out.
    assert!(push_until_acknowledged(
        &at_up,
        "tok-r1",
        &graph_base,
        "while-stalled"
    ));
    std::thread::sleep(Duration::from_secs(3));
    assert!(
        !has_item(&replica.addr, "while-stalled"),
        "nothing passes a stalled link"
    );
    link.unstall();
    assert!(push_until_acknowledged(
        &at_up,
        "tok-r1",
        &graph_base,
        "after-stall"
    ));
    assert!(
        eventually(30, || has_item(&replica.addr, "while-stalled")
            && has_item(&replica.addr, "after-stall")
            && head(&replica.addr) == head(&upstream.addr)),
        "the replica caught up after the stall: {:?} vs {:?}",
        head(&replica.addr),
        head(&upstream.addr)
    );
    for mut p in [upstream, replica] {
        let _ = p.child.kill();
        let _ = p.child.wait();
    }
}

/// A new experience item `name` holding a literal of `len` bytes.
fn patch_with_literal(graph_base: &str, name: &str, prev: &str, len: usize) -> String {
    let g = format!("<{graph_base}experiences/{name}>");
    let s = format!("<http://example.org/{name}>");
    let mut text = patch(graph_base, name, prev);
    text.push_str(&format!(
        "A {s} <http://www.w3.org/2000/01/rdf-schema#comment> \"{}\" {g} .\n",
        "x".repeat(len)
    ));
    text
}

fn site_status(addr: &str) -> serde_json::Value {
    json(addr, "/fleets/lab/follow").expect("follow status")
}

#[test]
fn a_patch_the_upstream_refuses_for_good_is_set_aside_and_the_next_ones_go_on() {
    let dir = tempfile::tempdir().expect("temp dir");
    let fleets = dir.path().join("fleets");
    write_fleet(&fleets, 4);
    // The upstream takes smaller literals than the site: an item the site
    // took is refused upstream with 413, whatever is resent.
    let upstream = start_hub_command(
        &["hub", "serve"],
        &dir.path().join("upstream"),
        &fleets,
        &["--reload-poll", "0", "--max-literal", "256"],
    );
    let graph_base = graph_base(&upstream.addr);
    let url = format!("http://{}", upstream.addr);
    let site_data = dir.path().join("site");
    let site = follower(dir.path(), &fleets, "site", &url, "tok-r4", &[]);
    let headers = [("Content-Type", "application/rdf-patch")];
    let h = head(&site.addr).expect("head");
    let big = patch_with_literal(&graph_base, "big", &h, 1000);
    let r = request(
        &site.addr,
        "POST",
        "/fleets/lab/changes",
        Some("tok-r2"),
        &headers,
        big.as_bytes(),
    )
    .expect("push");
    assert_eq!(r.status, 201, "the site takes it: {}", r.body);
    assert!(
        eventually(30, || site_status(&site.addr)["refused"]
            .as_array()
            .is_some_and(|r| r.len() == 1)),
        "the refused patch is set aside: {}",
        site_status(&site.addr)
    );
    let status = site_status(&site.addr);
    let refused = &status["refused"][0];
    assert_eq!(refused["status"], 413, "{status}");
    assert!(
        refused["error"]
            .as_str()
            .is_some_and(|e| e.contains("item_too_large")),
        "the upstream's error is kept: {status}"
    );
    let file = site_data
        .join("lab.git")
        .join(refused["file"].as_str().expect("file"));
    let kept = std::fs::read_to_string(&file).expect("the refused patch is kept");
    assert!(kept.contains("experiences/big"), "{kept}");
    // The next patch is not held behind it.
    let site_addr = site.addr.clone();
    assert!(push_until_acknowledged(
        &move || site_addr.clone(),
        "tok-r2",
        &graph_base,
        "after-refusal"
    ));
    assert!(
        eventually(30, || has_item(&upstream.addr, "after-refusal")),
        "the next patch reached the upstream"
    );
    assert!(
        !has_item(&upstream.addr, "big"),
        "the refused item is not upstream"
    );
    assert!(
        has_item(&site.addr, "big"),
        "the refused item stays at the site"
    );
    for mut p in [upstream, site] {
        let _ = p.child.kill();
        let _ = p.child.wait();
    }
}

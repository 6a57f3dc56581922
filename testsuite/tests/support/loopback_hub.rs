//! A real hub (`hub serve`'s own code) on 127.0.0.1:0 for the conformance
//! tests that drive it with outside clients (Python, a browser): fleet `lab`
//! in a temporary folder with the members the test names, stopped and
//! removed on drop; and [`python_checks`], which runs such a client's script.

use fleetkb_hub::config::{NewMember, add_member_with_token};
use fleetkb_hub::server::{ServeOptions, serve};
use fleetkb_hub::sparql::SparqlLimits;
use std::net::SocketAddr;
use std::path::Path;
use std::process::Command;

/// One member of fleet `lab`: id, role, token and platform.
pub struct Member<'a> {
    pub id: &'a str,
    pub role: &'a str,
    pub token: &'a str,
    pub platform: Option<&'a str>,
}

/// A hub serving fleet `lab` from a temporary folder, stopped on drop.
pub struct Hub {
    pub addr: SocketAddr,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<std::thread::JoinHandle<()>>,
    _dir: tempfile::TempDir,
}

impl Hub {
    pub fn start(members: &[Member<'_>]) -> Hub {
        let dir = tempfile::tempdir().expect("temp dir");
        let fleets = dir.path().join("fleets");
        std::fs::create_dir_all(&fleets).expect("fleets folder");
        for m in members {
            let member = NewMember {
                fleet: "lab",
                id: m.id,
                role: m.role,
                platform: m.platform,
            };
            add_member_with_token(&fleets, &member, m.token).expect("member added");
        }
        let options = ServeOptions {
            listen: "127.0.0.1:0".into(),
            data: dir.path().join("data"),
            fleets,
            max_body: 16 * 1024 * 1024,
            limits: fleetkb_core::limits::InputLimits::DEFAULT,
            sparql: SparqlLimits::default(),
            connections: fleetkb_hub::connections::ConnLimits::DEFAULT,
            write_queue: fleetkb_hub::supervisor::DEFAULT_QUEUE,
        };
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
        let thread = std::thread::spawn(move || {
            let runtime = tokio::runtime::Runtime::new().expect("tokio runtime");
            let result = runtime.block_on(serve(
                options,
                move |addr| {
                    let _ = ready_tx.send(addr);
                },
                async move {
                    let _ = stop_rx.await;
                },
            ));
            if let Err(e) = result {
                panic!("the hub failed: {e}");
            }
        });
        let addr = ready_rx
            .recv()
            .expect("the hub reports its address once it listens");
        Hub {
            addr,
            stop: Some(stop_tx),
            thread: Some(thread),
            _dir: dir,
        }
    }

    /// The fleet's API root, `http://{addr}/fleets/lab`.
    pub fn fleet_url(&self) -> String {
        format!("http://{}/fleets/lab", self.addr)
    }
}

impl Drop for Hub {
    fn drop(&mut self) {
        if let Some(stop) = self.stop.take() {
            let _ = stop.send(());
        }
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// Runs `python3 script args...`, a script that prints one line per check
/// and ends with "N passed, M failed"; panics with its output (naming
/// `what`) unless it exits 0 with no failure. Returns N.
pub fn python_checks(script: &Path, args: &[&std::ffi::OsStr], what: &str) -> usize {
    let output = Command::new("python3")
        .arg(script)
        .args(args)
        .output()
        .expect("python3 runs");
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{what}:\n{stdout}\n{stderr}");
    let last = stdout.lines().last().unwrap_or_default();
    assert!(last.ends_with(" passed, 0 failed"), "{stdout}\n{stderr}");
    last.split(' ')
        .next()
        .and_then(|n| n.parse().ok())
        .unwrap_or(0)
}

//! Helpers for tests that run the real `fleetkb` binary: start a hub on a
//! free loopback port and talk HTTP/1.1 to it over a plain `TcpStream`.

#![allow(dead_code)]

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

/// A running hub process and its address.
pub struct HubProcess {
    pub child: Child,
    pub addr: String,
}

/// Starts `fleetkb hub serve` and waits for its `listening on` line.
pub fn start_hub(data: &Path, fleets: &Path) -> HubProcess {
    start_hub_with(data, fleets, &[])
}

/// [`start_hub`] with more `hub serve` arguments.
pub fn start_hub_with(data: &Path, fleets: &Path, args: &[&str]) -> HubProcess {
    start_hub_command(&["hub", "serve"], data, fleets, args)
}

/// Starts `fleetkb {command} --listen 127.0.0.1:0 --data .. --fleets ..
/// {args}` (`hub serve`, or `hub follow` and its options) and waits for
/// its `listening on` line.
pub fn start_hub_command(
    command: &[&str],
    data: &Path,
    fleets: &Path,
    args: &[&str],
) -> HubProcess {
    let mut child = Command::new(env!("CARGO_BIN_EXE_fleetkb"))
        .args(command)
        .args(["--listen", "127.0.0.1:0", "--data"])
        .arg(data)
        .arg("--fleets")
        .arg(fleets)
        .args(args)
        .env("RUST_LOG", "warn")
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("the fleetkb binary starts");
    let addr = read_listen_addr(child.stdout.take().expect("piped stdout"));
    HubProcess { child, addr }
}

/// Reads a starting hub's first stdout line, `listening on http://ADDR`,
/// and returns ADDR.
pub fn read_listen_addr(stdout: impl Read) -> String {
    let mut line = String::new();
    BufReader::new(stdout)
        .read_line(&mut line)
        .expect("the hub prints its address");
    line.trim()
        .strip_prefix("listening on http://")
        .unwrap_or_else(|| panic!("unexpected first line {line:?}"))
        .to_owned()
}

/// Runs the `fleetkb` binary with `args` and waits for it.
pub fn fleetkb(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_fleetkb"))
        .args(args)
        .output()
        .expect("the fleetkb binary runs")
}

/// A finished command's status, stdout and stderr, for assertion messages.
pub fn text(o: &std::process::Output) -> String {
    format!(
        "status {:?}\nstdout {}\nstderr {}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// A response: status and body.
#[derive(Debug)]
pub struct Answer {
    pub status: u16,
    pub body: String,
}

/// One request with `Connection: close`; `Err` when the connection fails
/// or breaks before the whole response arrived.
pub fn request(
    addr: &str,
    method: &str,
    path: &str,
    token: Option<&str>,
    headers: &[(&str, &str)],
    body: &[u8],
) -> std::io::Result<Answer> {
    let mut s = TcpStream::connect(addr)?;
    s.set_read_timeout(Some(Duration::from_secs(30)))?;
    let mut head = format!(
        "{method} {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\nContent-Length: {}\r\n",
        body.len()
    );
    if let Some(t) = token {
        head.push_str(&format!("Authorization: Bearer {t}\r\n"));
    }
    for (k, v) in headers {
        head.push_str(&format!("{k}: {v}\r\n"));
    }
    head.push_str("\r\n");
    s.write_all(head.as_bytes())?;
    s.write_all(body)?;
    let mut raw = Vec::new();
    s.read_to_end(&mut raw)?;
    let text = String::from_utf8_lossy(&raw).into_owned();
    let (head, rest) = text
        .split_once("\r\n\r\n")
        .ok_or_else(|| std::io::Error::other("incomplete response"))?;
    let status = head
        .split_whitespace()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .ok_or_else(|| std::io::Error::other("no status"))?;
    let lower = head.to_ascii_lowercase();
    let body = if lower.contains("transfer-encoding: chunked") {
        dechunk(rest).ok_or_else(|| std::io::Error::other("truncated chunked body"))?
    } else {
        let len = lower
            .lines()
            .find_map(|l| l.strip_prefix("content-length: "))
            .and_then(|v| v.trim().parse::<usize>().ok());
        if len.is_some_and(|len| rest.len() < len) {
            return Err(std::io::Error::other("truncated body"));
        }
        rest.to_owned()
    };
    Ok(Answer { status, body })
}

fn dechunk(mut s: &str) -> Option<String> {
    let mut out = String::new();
    loop {
        let (size, rest) = s.split_once("\r\n")?;
        let n = usize::from_str_radix(size.trim(), 16).ok()?;
        if n == 0 {
            return Some(out);
        }
        out.push_str(rest.get(..n)?);
        s = rest.get(n + 2..)?;
    }
}

pub fn git(dir: &Path, args: &[&str]) -> std::process::Output {
    Command::new("git")
        .args(args)
        .current_dir(dir)
        .env("GIT_CONFIG_GLOBAL", "/dev/null")
        .env("GIT_CONFIG_NOSYSTEM", "1")
        .output()
        .expect("git runs")
}

/// A fleet `lab` with robots r1..rN whose tokens are `tok-r{i}`, plus an
/// operator `op` (`tok-op`).
pub fn write_fleet(fleets: &Path, robots: usize) {
    use fleetkb_hub::config::{NewMember, add_member_with_token};
    std::fs::create_dir_all(fleets).expect("fleets folder");
    let mut members: Vec<(String, &str)> =
        (1..=robots).map(|i| (format!("r{i}"), "robot")).collect();
    members.push(("op".into(), "operator"));
    for (id, role) in &members {
        let new = NewMember {
            fleet: "lab",
            id,
            role,
            platform: None,
        };
        add_member_with_token(fleets, &new, &format!("tok-{id}")).expect("member added");
    }
}

/// `fleetkb agent init` of `{root}/kb-{robot}` for `robot` of fleet `lab`
/// at `hub` (a base URL) with its token `tok-{robot}`; panics unless it
/// succeeds, and returns the KB folder.
pub fn init_kb(root: &Path, hub: &str, robot: &str) -> String {
    let kb = root.join(format!("kb-{robot}")).display().to_string();
    let token = format!("tok-{robot}");
    let o = fleetkb(&[
        "agent", "init", "--kb", &kb, "--hub", hub, "--fleet", "lab", "--robot", robot, "--token",
        &token,
    ]);
    assert!(o.status.success(), "{}", text(&o));
    kb
}

/// A hub process killed when dropped (a failing test leaves no hub behind).
pub struct KilledOnDrop(pub HubProcess);

impl Drop for KilledOnDrop {
    fn drop(&mut self) {
        let _ = self.0.child.kill();
        let _ = self.0.child.wait();
    }
}

/// A fleet `lab` under `root/fleets` whose robots are `(id, platform)` with
/// tokens `tok-{id}`, served by a hub on `root/data`; returns the hub and
/// its base URL.
pub fn hub_with_robots(root: &Path, robots: &[(&str, &str)]) -> (KilledOnDrop, String) {
    use fleetkb_hub::config::{NewMember, add_member_with_token};
    let fleets = root.join("fleets");
    std::fs::create_dir_all(&fleets).expect("fleets folder");
    for (id, platform) in robots {
        let new = NewMember {
            fleet: "lab",
            id,
            role: "robot",
            platform: Some(platform),
        };
        add_member_with_token(&fleets, &new, &format!("tok-{id}")).expect("member added");
    }
    let hub = KilledOnDrop(start_hub(&root.join("data"), &fleets));
    let url = format!("http://{}", hub.0.addr);
    (hub, url)
}

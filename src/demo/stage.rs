//! The demo's stage: the shipped `demo` fleet and the three platforms
//! written into a temporary folder, the hub serving it on loopback, and one
//! robot agent per robot member.
//!
//! The one thing to know: the hub runs on its own thread and tokio runtime,
//! exactly as `fleetkb hub serve` runs it, while the robots' blocking sync
//! clients run on the demo's thread; everything between them is HTTP.

use super::Narrator;
use super::robot::DemoRobot;
use anyhow::{Context, anyhow};
use fleetkb_agent::platform::PlatformLibrary;
use fleetkb_agent::sync::{HubClient, Timeouts};
use fleetkb_hub::server::{ServeOptions, serve, shutdown_signal};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::thread::JoinHandle;

/// The shipped demo fleet (`fleets/demo.toml`).
const FLEET: &str = include_str!("../../fleets/demo.toml");

/// The platforms of `robots/`: folder, file name, text. Also what
/// `agent assess` uses when there is no `./robots` ([`write_platforms`]).
const PLATFORM_FILES: [(&str, &str, &str); 6] = [
    (
        "panda",
        "profile.toml",
        include_str!("../../robots/panda/profile.toml"),
    ),
    (
        "panda",
        "panda.urdf",
        include_str!("../../robots/panda/panda.urdf"),
    ),
    (
        "tiago",
        "profile.toml",
        include_str!("../../robots/tiago/profile.toml"),
    ),
    (
        "tiago",
        "tiago.urdf",
        include_str!("../../robots/tiago/tiago.urdf"),
    ),
    (
        "icub",
        "profile.toml",
        include_str!("../../robots/icub/profile.toml"),
    ),
    (
        "icub",
        "icub.urdf",
        include_str!("../../robots/icub/icub.urdf"),
    ),
];

/// The robots of the demo fleet and their platforms.
pub const ROBOTS: [(&str, &str); 3] = [
    ("panda-1", "panda"),
    ("tiago-1", "tiago"),
    ("icub-1", "icub"),
];

/// The fleet's published demo token of a member.
pub fn token(member: &str) -> String {
    format!("demo-{member}-token")
}

/// Everything a scene acts on.
pub struct Stage {
    pub folder: PathBuf,
    pub url: String,
    pub platforms: PlatformLibrary,
    robots: Vec<DemoRobot>,
    hub: Option<EmbeddedHub>,
}

impl Stage {
    /// Writes the fleet and platforms under `folder`, starts the hub on
    /// `listen` and makes the three robots' knowledge bases.
    pub fn open(folder: &Path, listen: &str, serving: bool) -> anyhow::Result<Stage> {
        let fleets = folder.join("fleets");
        write(&fleets.join("demo.toml"), FLEET)?;
        write_platforms(&folder.join("robots"))?;
        let hub = EmbeddedHub::start(folder.join("data"), fleets, listen, serving)?;
        let url = format!("http://{}", hub.addr);
        let platforms = PlatformLibrary::new(folder.join("robots"));
        let mut robots = Vec::new();
        for (id, platform) in ROBOTS {
            let p = platforms
                .get(platform)
                .with_context(|| format!("platform {platform} of {id}"))?;
            robots.push(DemoRobot::create(
                &folder.join("robots-kb").join(id),
                &url,
                id,
                p,
            )?);
        }
        Ok(Stage {
            folder: folder.to_owned(),
            url,
            platforms,
            robots,
            hub: Some(hub),
        })
    }

    /// Says where the hub is and who takes part.
    pub fn introduce(&self, n: &mut Narrator) -> anyhow::Result<()> {
        n.line(
            "fleetkb demo: three robots of different makes share what they learn through one hub.",
        )?;
        n.line("")?;
        n.say(
            "hub",
            format!(
                "{} serving fleet `demo` (a git repository in {})",
                self.url,
                self.folder.join("data").display()
            ),
        )?;
        for r in &self.robots {
            let p = &r.platform;
            n.say(
                &r.id,
                format!(
                    "{} ({} movable joints; {}), knowledge base in {}",
                    p.profile.platform,
                    p.model.dof(),
                    p.profile.capabilities.join(", "),
                    r.kb.dir().display()
                ),
            )?;
        }
        n.say("operator", "settles clashes through the hub's HTTP API")
    }

    /// The robot with this member id.
    pub fn robot(&mut self, id: &str) -> anyhow::Result<&mut DemoRobot> {
        self.robots
            .iter_mut()
            .find(|r| r.id == id)
            .ok_or_else(|| anyhow!("no robot {id} on the stage"))
    }

    /// The robot with this member id and the platforms (both at once, for
    /// a simulated executor that borrows the platforms while the robot's
    /// knowledge base changes).
    pub fn robot_with_platforms(
        &mut self,
        id: &str,
    ) -> anyhow::Result<(&mut DemoRobot, &PlatformLibrary)> {
        let robot = self
            .robots
            .iter_mut()
            .find(|r| r.id == id)
            .ok_or_else(|| anyhow!("no robot {id} on the stage"))?;
        Ok((robot, &self.platforms))
    }

    /// A client of the fleet with a member's demo token (the operator's,
    /// the viewer's).
    pub fn client(&self, member: &str) -> anyhow::Result<HubClient> {
        Ok(HubClient::new(
            &self.url,
            "demo",
            Some(&token(member)),
            Timeouts::default(),
        )?)
    }

    /// Stops the hub and waits for it.
    pub fn stop(&mut self) -> anyhow::Result<()> {
        match self.hub.take() {
            Some(hub) => hub.stop(),
            None => Ok(()),
        }
    }

    /// `--serve`: prints how to reach the hub and waits for Ctrl-C.
    pub fn serve_until_stopped(&mut self, n: &mut Narrator) -> anyhow::Result<()> {
        n.line("")?;
        n.line(&format!(
            "The hub keeps running at {} until Ctrl-C (the data folder goes with it).",
            self.url
        ))?;
        n.line(&format!(
            "Open {}/ in a browser for the operator's console.",
            self.url
        ))?;
        n.line("Tokens: demo-panda-1-token, demo-tiago-1-token, demo-icub-1-token (robots), demo-operator-token (operator), demo-viewer-token (reader). Try:")?;
        n.line(&format!(
            "  curl -s -H 'Authorization: Bearer demo-viewer-token' {}/fleets/demo",
            self.url
        ))?;
        n.line(&format!(
            "  curl -s -H 'Authorization: Bearer demo-viewer-token' -H 'Accept: text/csv' {}/fleets/demo/sparql --data-urlencode 'query=SELECT ?g (COUNT(*) AS ?n) WHERE {{ GRAPH ?g {{ ?s ?p ?o }} }} GROUP BY ?g'",
            self.url
        ))?;
        match self.hub.take() {
            Some(hub) => hub.join(),
            None => Ok(()),
        }
    }
}

/// Writes the platforms compiled into the binary under `robots`
/// (`robots/panda/profile.toml`, ...), the folder `PlatformLibrary` reads.
pub fn write_platforms(robots: &Path) -> anyhow::Result<()> {
    for (platform, file, text) in PLATFORM_FILES {
        write(&robots.join(platform).join(file), text)?;
    }
    Ok(())
}

/// The names of the platforms compiled into the binary.
pub fn platform_names() -> Vec<&'static str> {
    let mut names: Vec<&str> = PLATFORM_FILES.iter().map(|(p, _, _)| *p).collect();
    names.dedup();
    names
}

fn write(path: &Path, text: &str) -> anyhow::Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot make {}", dir.display()))?;
    }
    std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))
}

/// The hub on its own thread and runtime.
struct EmbeddedHub {
    addr: SocketAddr,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    thread: JoinHandle<Result<(), String>>,
}

impl EmbeddedHub {
    /// Starts serving and returns once the port is bound and the fleet
    /// loaded. With `on_signal`, Ctrl-C or SIGTERM stops it too.
    fn start(
        data: PathBuf,
        fleets: PathBuf,
        listen: &str,
        on_signal: bool,
    ) -> anyhow::Result<EmbeddedHub> {
        let options = ServeOptions {
            listen: listen.to_owned(),
            data,
            fleets,
            max_body: 16 * 1024 * 1024,
            limits: fleetkb_core::limits::InputLimits::DEFAULT,
            sparql: fleetkb_hub::sparql::SparqlLimits::default(),
            connections: fleetkb_hub::connections::ConnLimits::DEFAULT,
            write_queue: fleetkb_hub::supervisor::DEFAULT_QUEUE,
        };
        let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
        let (ready_tx, ready_rx) = mpsc::channel::<SocketAddr>();
        let thread = std::thread::Builder::new()
            .name("fleetkb-demo-hub".into())
            .spawn(move || -> Result<(), String> {
                let runtime = tokio::runtime::Builder::new_multi_thread()
                    .worker_threads(2)
                    .enable_all()
                    .build()
                    .map_err(|e| format!("cannot start the hub's runtime: {e}"))?;
                let stop = async move {
                    if on_signal {
                        tokio::select! {
                            _ = stop_rx => {},
                            () = shutdown_signal() => {},
                        }
                    } else {
                        let _ = stop_rx.await;
                    }
                };
                let ready = move |addr| {
                    let _ = ready_tx.send(addr);
                };
                runtime
                    .block_on(serve(options, ready, stop))
                    .map_err(|e| e.to_string())
            })
            .context("cannot start the hub's thread")?;
        match ready_rx.recv() {
            Ok(addr) => Ok(EmbeddedHub {
                addr,
                stop: Some(stop_tx),
                thread,
            }),
            // The thread ended before it was ready: its error says why.
            Err(_) => Err(match thread.join() {
                Ok(Err(e)) => anyhow!("the hub did not start: {e}"),
                Ok(Ok(())) => anyhow!("the hub stopped before it was ready"),
                Err(_) => anyhow!("the hub's thread panicked while starting"),
            }),
        }
    }

    fn stop(mut self) -> anyhow::Result<()> {
        if let Some(stop) = self.stop.take() {
            let _ = stop.send(());
        }
        self.join()
    }

    fn join(self) -> anyhow::Result<()> {
        match self.thread.join() {
            Ok(r) => r.map_err(|e| anyhow!("the hub failed: {e}")),
            Err(_) => Err(anyhow!("the hub's thread panicked")),
        }
    }
}

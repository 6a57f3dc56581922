//! A fleet fetched from its upstream hub over git's smart HTTP protocol
//! (`fleetkb hub follow`, SPEC section 12): libgit2's fetch, with the
//! member's token as a bearer header.
//!
//! A fetch brings objects and two kinds of ref outside the hub's own
//! names: `refs/fleetkb/upstream/main` and `refs/fleetkb/upstream/robots/*`
//! (loose files libgit2 writes; [`super::read_refs`] never reads them).
//! The hub's refs (`refs/heads/main`, `refs/robots/*` in `packed-refs`)
//! are moved only by the writer thread, except by [`bootstrap`], which
//! runs before a fleet opens, as the seeding of a new fleet does.
//!
//! A fetch never waits for ever: [`set_timeouts`] gives libgit2's sockets
//! a connect and a read/write timeout, so an upstream that accepts the
//! connection and then sends nothing fails the fetch (retried by the
//! follower) instead of holding it.

use super::{MAIN_REF, RepoError, refs::write_packed_refs};
use git2::{Oid, Repository};
use std::collections::BTreeMap;
use std::path::Path;

/// Where the upstream's main is kept after a fetch.
pub const UPSTREAM_MAIN: &str = "refs/fleetkb/upstream/main";
const UPSTREAM_ROBOTS: &str = "refs/fleetkb/upstream/robots/";

/// The upstream's refs as the last fetch saw them.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UpstreamRefs {
    pub main: Oid,
    /// Robot name to its last pushed commit (`refs/robots/{robot}` there).
    pub robots: BTreeMap<String, Oid>,
}

impl UpstreamRefs {
    /// The refs as the hub keeps them (`refs/heads/main`, `refs/robots/*`).
    pub fn as_hub_refs(&self) -> BTreeMap<String, Oid> {
        let mut out: BTreeMap<String, Oid> = self
            .robots
            .iter()
            .map(|(r, c)| (super::robot_ref(r), *c))
            .collect();
        out.insert(MAIN_REF.to_owned(), self.main);
        out
    }
}

/// Sets libgit2's socket timeouts for this process: `connect` to open a
/// connection, `io` for each read or write on it. libgit2 0.21 offers them
/// only as process-wide options whose setters are `unsafe` (they write C
/// globals without synchronization), so this is the one place the hub
/// uses `unsafe`; it takes effect only the first time it is called, which
/// [`crate::follow::prepare`] does before this process fetches anything,
/// so no fetch reads the globals while they are written.
#[allow(unsafe_code)]
pub fn set_timeouts(connect: std::time::Duration, io: std::time::Duration) {
    static ONCE: std::sync::Once = std::sync::Once::new();
    let ms = |d: std::time::Duration| i32::try_from(d.as_millis()).unwrap_or(i32::MAX).max(1);
    ONCE.call_once(|| {
        // SAFETY: called once (the `Once`), before any fetch of this
        // process: nothing reads these two integers while they change.
        // They cannot fail (libgit2 returns an error only for unknown
        // options), so the results say nothing.
        unsafe {
            let _ = git2::opts::set_server_connect_timeout_in_milliseconds(ms(connect));
            let _ = git2::opts::set_server_timeout_in_milliseconds(ms(io));
        }
    });
}

/// Fetches main and every robot ref of `url` (a fleet's
/// `.../fleets/{f}/git`) into the repository at `path`.
pub fn fetch(path: &Path, url: &str, token: &str) -> Result<UpstreamRefs, RepoError> {
    let repo = super::open(path)?;
    let mut remote = repo.remote_anonymous(url)?;
    let mut options = git2::FetchOptions::new();
    let header = format!("Authorization: Bearer {token}");
    options.custom_headers(&[header.as_str()]);
    options.download_tags(git2::AutotagOption::None);
    remote.fetch(
        &[
            &format!("+{MAIN_REF}:{UPSTREAM_MAIN}"),
            &format!("+refs/robots/*:{UPSTREAM_ROBOTS}*"),
        ],
        Some(&mut options),
        None,
    )?;
    upstream_refs(&repo)
}

/// The upstream refs the last fetch left.
fn upstream_refs(repo: &Repository) -> Result<UpstreamRefs, RepoError> {
    let main = repo.refname_to_id(UPSTREAM_MAIN)?;
    let mut robots = BTreeMap::new();
    for r in repo.references_glob(&format!("{UPSTREAM_ROBOTS}*"))? {
        let r = r?;
        if let (Ok(name), Some(id)) = (r.name(), r.target())
            && let Some(robot) = name.strip_prefix(UPSTREAM_ROBOTS)
        {
            robots.insert(robot.to_owned(), id);
        }
    }
    Ok(UpstreamRefs { main, robots })
}

/// Makes a fleet repository that has no main yet a copy of its upstream's
/// (same commits, same refs), so that the fleet opens on the upstream's
/// history instead of seeding a new one. Runs before the fleet opens (no
/// writer yet); a repository that has a main is left as it is. The
/// copied main, when it copied.
pub fn bootstrap(path: &Path, url: &str, token: &str) -> Result<Option<Oid>, RepoError> {
    let (repo, _) = super::open_or_init(path)?;
    if super::read_refs(&repo)?.contains_key(MAIN_REF) {
        return Ok(None);
    }
    drop(repo);
    let upstream = fetch(path, url, token)?;
    write_packed_refs(path, &upstream.as_hub_refs())?;
    Ok(Some(upstream.main))
}

/// Whether `descendant` is `ancestor` or has it in its history.
pub fn descends_from(repo: &Repository, descendant: Oid, ancestor: Oid) -> Result<bool, RepoError> {
    Ok(descendant == ancestor || repo.graph_descendant_of(descendant, ancestor)?)
}

/// Replaces the file `name` in the repository folder with `bytes`, so that
/// a reader sees the old or the new content, never a mix: a temporary
/// file, fsynced, renamed, then the folder fsynced.
pub fn write_file_atomically(path: &Path, name: &str, bytes: &[u8]) -> Result<(), RepoError> {
    let temp = super::pack::write_temp(path.join(format!(".{name}.tmp")), bytes)?;
    temp.rename_to(&path.join(name))?;
    super::pack::sync_dir(path)
}

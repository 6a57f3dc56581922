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

//! Git's smart HTTP protocol, read only, at `/fleets/{fleet}/git` (SPEC
//! section 12): `git clone` and `git fetch` from stock git or libgit2, with
//! the fleet's tokens (any member may read).
//!
//! The protocol's negotiation (refs advertisement, wants and haves, protocol
//! v2, pack building) is not ours: the hub runs git's own CGI program, `git
//! http-backend`, once per request, as git's documentation sets it up behind
//! a web server. libgit2 has no server side of the protocol, and writing
//! `upload-pack` again would be the most intricate code in the hub for what
//! git already does. What the hub adds is the door: the token (as `Bearer`,
//! or as the password of `Basic`, which is what git's credential helpers
//! send after a `401` with `WWW-Authenticate: Basic`), the fleet, and that
//! only `git-upload-pack` passes: the hub stays the only writer of a fleet's
//! repository, so `git push` is refused with a message saying where writes
//! go.
//!
//! Reading while the writer writes is safe for the same reasons it is for
//! the hub's own readers (see [`crate::repo`]): packs and `packed-refs` are
//! replaced by rename, and git re-scans the pack folder on a miss.

use crate::http::{ApiError, ApiResult, AppState, Need, authorize, read_body};
use axum::Router;
use axum::body::Body;
use axum::extract::{Path, RawQuery, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::routing::{any, get, post};
use base64::Engine;
use std::process::Stdio;
use std::time::Duration;
use tokio::io::{AsyncBufReadExt, AsyncReadExt, AsyncWriteExt, BufReader};
use tokio::process::Command;

/// The largest request body `git-upload-pack` takes: the client's wants
/// and haves (about 50 bytes a commit it has), gzip-compressed or not.
const MAX_REQUEST: usize = 32 << 20;

/// How long one `git http-backend` run may take before it is killed (a
/// clone of a big fleet streams for a while; a stuck client does not hold
/// a process forever).
const MAX_RUN: Duration = Duration::from_secs(30 * 60);

/// The git routes of the hub's router.
pub fn routes() -> Router<AppState> {
    Router::new()
        .route("/fleets/{fleet}/git/info/refs", get(info_refs))
        .route("/fleets/{fleet}/git/git-upload-pack", post(upload_pack))
        .route("/fleets/{fleet}/git/git-receive-pack", post(receive_pack))
        .route("/fleets/{fleet}/git/{*rest}", any(dumb))
}

/// `GET info/refs?service=git-upload-pack`: the refs advertisement.
async fn info_refs(
    State(hub): State<AppState>,
    Path(fleet): Path<String>,
    RawQuery(query): RawQuery,
    headers: HeaderMap,
) -> Response {
    let query = query.unwrap_or_default();
    let service = query
        .split('&')
        .find_map(|kv| kv.strip_prefix("service="))
        .unwrap_or("");
    let request = match GitRequest::authorized(&hub, &headers, &fleet) {
        Ok(r) => r,
        Err(denied) => return denied,
    };
    let run = async {
        match service {
            "git-upload-pack" => {}
            "git-receive-pack" => return Err(writes_go_elsewhere(&fleet)),
            "" => {
                return Err(ApiError::bad_request(
                    "this hub speaks git's smart HTTP protocol only: info/refs needs ?service=git-upload-pack (use git 1.6.6 or later)",
                ));
            }
            other => {
                return Err(ApiError::bad_request(format!(
                    "unknown git service {other:?}; the hub serves git-upload-pack (clone, fetch)"
                )));
            }
        }
        request.run("GET", "info/refs", &query, Vec::new()).await
    };
    run.await.unwrap_or_else(|e| e.into_response())
}

/// `POST git-upload-pack`: one round of the negotiation, then the pack.
async fn upload_pack(
    State(hub): State<AppState>,
    Path(fleet): Path<String>,
    headers: HeaderMap,
    body: Body,
) -> Response {
    let request = match GitRequest::authorized(&hub, &headers, &fleet) {
        Ok(r) => r,
        Err(denied) => return denied,
    };
    let run = async {
        let body = read_body(&headers, body, MAX_REQUEST).await?;
        request.run("POST", "git-upload-pack", "", body).await
    };
    run.await.unwrap_or_else(|e| e.into_response())
}

/// `git push`: refused, with where writes go (after the token and fleet
/// checks, as every handler makes them).
async fn receive_pack(
    State(hub): State<AppState>,
    Path(fleet): Path<String>,
    headers: HeaderMap,
) -> Response {
    match GitRequest::authorized(&hub, &headers, &fleet) {
        Ok(_) => writes_go_elsewhere(&fleet).into_response(),
        Err(denied) => denied,
    }
}

/// The dumb protocol's file paths (`HEAD`, `objects/...`): not served.
async fn dumb(Path((_, rest)): Path<(String, String)>) -> Response {
    ApiError::not_found(format!(
        "git path {rest:?} is not served: the hub speaks git's smart HTTP protocol only (info/refs?service=git-upload-pack, git-upload-pack)"
    ))
    .into_response()
}

fn writes_go_elsewhere(fleet: &str) -> ApiError {
    ApiError::forbidden(format!(
        "the hub is the only writer of fleet {fleet}'s repository: robots push with `fleetkb agent sync` or POST /fleets/{fleet}/changes, operators resolve conflicts over HTTP; the git endpoint is read only (clone, fetch)"
    ))
}

/// An authorized request for one fleet's repository.
struct GitRequest {
    /// `{data}`, git's project root.
    root: std::path::PathBuf,
    /// `{fleet}.git`, the repository below the root.
    repo: String,
    member: String,
    headers: HeaderMap,
}

impl GitRequest {
    /// Checks the token (Bearer, or Basic with the token as password) and
    /// the fleet; a missing or unknown token answers 401 with the Basic
    /// challenge git's credential helpers answer.
    fn authorized(
        hub: &AppState,
        headers: &HeaderMap,
        fleet: &str,
    ) -> Result<GitRequest, Response> {
        let bearer = bearer_from_basic(headers);
        let (f, caller) = authorize(hub, bearer.as_ref().unwrap_or(headers), fleet, Need::Read)
            .map_err(challenge)?;
        let path = f.repo_path();
        let (Some(root), Some(repo)) = (path.parent(), path.file_name()) else {
            return Err(ApiError::internal(format!(
                "fleet {fleet}'s repository path {} has no parent folder",
                path.display()
            ))
            .into_response());
        };
        Ok(GitRequest {
            root: root.to_owned(),
            repo: repo.to_string_lossy().into_owned(),
            member: caller.member.to_string(),
            headers: headers.clone(),
        })
    }

    /// Runs `git http-backend` for `path` below the repository and answers
    /// with what it prints: its CGI headers, then its body, streamed.
    async fn run(
        &self,
        method: &str,
        path: &str,
        query: &str,
        body: Vec<u8>,
    ) -> ApiResult<Response> {
        let header = |name: header::HeaderName| {
            self.headers
                .get(name)
                .and_then(|v| v.to_str().ok())
                .unwrap_or("")
                .to_owned()
        };
        let mut command = Command::new("git");
        command
            .arg("http-backend")
            .env("GIT_PROJECT_ROOT", &self.root)
            .env("GIT_HTTP_EXPORT_ALL", "1")
            .env("PATH_INFO", format!("/{}/{path}", self.repo))
            .env("REQUEST_METHOD", method)
            .env("QUERY_STRING", query)
            .env("CONTENT_TYPE", header(header::CONTENT_TYPE))
            .env("CONTENT_LENGTH", body.len().to_string())
            .env("HTTP_CONTENT_ENCODING", header(header::CONTENT_ENCODING))
            .env(
                "GIT_PROTOCOL",
                self.headers
                    .get("git-protocol")
                    .and_then(|v| v.to_str().ok())
                    .unwrap_or(""),
            )
            .env("REMOTE_USER", &self.member)
            // The hub's own settings, whatever the machine's git config says;
            // and receive-pack off even if a request got this far.
            .env("GIT_CONFIG_NOSYSTEM", "1")
            .env("GIT_CONFIG_GLOBAL", "/dev/null")
            .env("GIT_CONFIG_COUNT", "1")
            .env("GIT_CONFIG_KEY_0", "http.receivepack")
            .env("GIT_CONFIG_VALUE_0", "false")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .kill_on_drop(true);
        let mut child = command.spawn().map_err(|e| {
            ApiError::new(
                StatusCode::SERVICE_UNAVAILABLE,
                "git_unavailable",
                format!("the hub cannot run `git http-backend` ({e}); install git on the hub's machine to serve clones"),
            )
        })?;
        let (Some(mut stdin), Some(stdout), Some(mut stderr)) =
            (child.stdin.take(), child.stdout.take(), child.stderr.take())
        else {
            return Err(ApiError::internal("git http-backend has no pipes"));
        };
        // The body goes in while the answer comes out (a big answer would
        // otherwise fill its pipe while we still write).
        tokio::spawn(async move {
            let _ = stdin.write_all(&body).await;
        });
        let repo = self.repo.clone();
        let member = self.member.clone();
        let mut out = BufReader::new(stdout);
        let cgi = match read_cgi_headers(&mut out).await {
            Ok(cgi) => cgi,
            Err(e) => {
                let mut text = String::new();
                let _ = (&mut stderr).take(4096).read_to_string(&mut text).await;
                let _ = child.kill().await;
                return Err(ApiError::internal(format!(
                    "git http-backend for {repo} gave no answer ({e}): {}",
                    text.trim()
                )));
            }
        };
        // The process ends on its own once the client has read the pack (or
        // left: its pipe breaks); one that hangs is killed after MAX_RUN.
        tokio::spawn(async move {
            let mut text = String::new();
            let _ = (&mut stderr).take(64 << 10).read_to_string(&mut text).await;
            match tokio::time::timeout(MAX_RUN, child.wait()).await {
                Ok(Ok(status)) if status.success() => {}
                Ok(status) => {
                    tracing::warn!(repository = %repo, member = %member, status = ?status, stderr = %text.trim(), "git http-backend failed");
                }
                Err(_) => {
                    let _ = child.kill().await;
                    tracing::warn!(repository = %repo, member = %member, "git http-backend ran too long and was killed");
                }
            }
        });
        let stream = futures_util::stream::unfold(out, |mut out| async move {
            let mut chunk = vec![0u8; 64 << 10];
            match out.read(&mut chunk).await {
                Ok(0) => None,
                Ok(n) => {
                    chunk.truncate(n);
                    Some((Ok::<_, std::io::Error>(bytes::Bytes::from(chunk)), out))
                }
                Err(e) => Some((Err(e), out)),
            }
        });
        let mut response = Response::new(Body::from_stream(stream));
        *response.status_mut() = cgi.status;
        for (name, value) in cgi.headers {
            response.headers_mut().append(name, value);
        }
        Ok(response)
    }
}

/// The status and headers a CGI program printed before its body.
struct CgiHead {
    status: StatusCode,
    headers: Vec<(header::HeaderName, HeaderValue)>,
}

async fn read_cgi_headers<R: tokio::io::AsyncBufRead + Unpin>(
    out: &mut R,
) -> Result<CgiHead, String> {
    let mut head = CgiHead {
        status: StatusCode::OK,
        headers: Vec::new(),
    };
    let mut line = String::new();
    for _ in 0..64 {
        line.clear();
        let n = out
            .take(8192)
            .read_line(&mut line)
            .await
            .map_err(|e| e.to_string())?;
        if n == 0 {
            return Err("it ended before its headers did".into());
        }
        let text = line.trim_end_matches(['\r', '\n']);
        if text.is_empty() {
            return Ok(head);
        }
        let Some((name, value)) = text.split_once(':') else {
            return Err(format!("header line {text:?} has no colon"));
        };
        let value = value.trim();
        if name.eq_ignore_ascii_case("status") {
            let code = value.split(' ').next().unwrap_or("");
            head.status = code
                .parse::<u16>()
                .ok()
                .and_then(|c| StatusCode::from_u16(c).ok())
                .ok_or_else(|| format!("status {value:?} is not an HTTP status"))?;
            continue;
        }
        let name = header::HeaderName::from_bytes(name.trim().as_bytes())
            .map_err(|_| format!("header name {name:?} is not valid"))?;
        let value = HeaderValue::from_str(value)
            .map_err(|_| format!("header {name} has an invalid value"))?;
        head.headers.push((name, value));
    }
    Err("more than 64 header lines".into())
}

/// `Authorization: Basic base64(user:token)` as `Bearer token`, for git's
/// credential helpers; `None` when the header is not Basic.
fn bearer_from_basic(headers: &HeaderMap) -> Option<HeaderMap> {
    let value = headers.get(header::AUTHORIZATION)?.to_str().ok()?;
    let (scheme, encoded) = value.trim_start().split_once(' ')?;
    if !scheme.eq_ignore_ascii_case("basic") {
        return None;
    }
    let decoded = base64::engine::general_purpose::STANDARD
        .decode(encoded.trim())
        .ok()?;
    let text = String::from_utf8(decoded).ok()?;
    let (_, token) = text.split_once(':')?;
    let mut headers = headers.clone();
    headers.insert(
        header::AUTHORIZATION,
        HeaderValue::from_str(&format!("Bearer {token}")).ok()?,
    );
    Some(headers)
}

/// A 401 from the token check, with the challenge that makes git ask its
/// credential helper (user name: anything; password: the token).
fn challenge(e: ApiError) -> Response {
    let unauthorized = e.status == StatusCode::UNAUTHORIZED;
    let mut response = e.into_response();
    if unauthorized {
        response.headers_mut().insert(
            header::WWW_AUTHENTICATE,
            HeaderValue::from_static(
                "Basic realm=\"fleetkb (user: any name, password: your token)\"",
            ),
        );
    }
    response
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn cgi_headers_give_status_and_headers_then_stop_at_the_blank_line() {
        let text = b"Status: 403 Forbidden\r\nContent-Type: text/plain\r\n\r\nbody".to_vec();
        let mut reader = BufReader::new(&text[..]);
        let head = read_cgi_headers(&mut reader).await.expect("headers");
        assert_eq!(head.status, StatusCode::FORBIDDEN);
        assert_eq!(head.headers.len(), 1);
        let mut rest = String::new();
        reader.read_to_string(&mut rest).await.expect("rest");
        assert_eq!(rest, "body");
    }

    #[tokio::test]
    async fn cgi_output_without_its_blank_line_is_an_error_naming_why() {
        for (text, expected) in [
            (&b"Content-Type: x\r\n"[..], "ended before its headers"),
            (b"no colon here\r\n\r\n", "has no colon"),
            (b"Status: nine\r\n\r\n", "not an HTTP status"),
        ] {
            let mut reader = BufReader::new(text);
            let err = read_cgi_headers(&mut reader).await.err().expect("an error");
            assert!(err.contains(expected), "{err}");
        }
    }

    #[test]
    fn basic_credentials_carry_the_token_as_password() {
        let mut headers = HeaderMap::new();
        let encoded = base64::engine::general_purpose::STANDARD.encode("git:tok-r1");
        headers.insert(
            header::AUTHORIZATION,
            HeaderValue::from_str(&format!("basic {encoded}")).expect("ascii"),
        );
        let converted = bearer_from_basic(&headers).expect("converted");
        assert_eq!(converted[header::AUTHORIZATION], "Bearer tok-r1");
        let mut bearer = HeaderMap::new();
        bearer.insert(
            header::AUTHORIZATION,
            HeaderValue::from_static("Bearer tok-r1"),
        );
        assert!(bearer_from_basic(&bearer).is_none());
    }
}

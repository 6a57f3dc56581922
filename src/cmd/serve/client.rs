//! How an `agent` command reaches its knowledge base: it takes the
//! folder's lock for the length of the command (waiting a little while
//! another command holds it), or, when a running `agent serve` holds the
//! folder, goes through that service's local HTTP API, whose address the
//! lock file records.
//!
//! The one thing to know: a command never opens a folder a service holds;
//! the service's answer is printed as the command would print its own,
//! with the same exit codes.

use fleetkb_agent::service::{Holder, KbLock, LockError};
use serde_json::Value;
use std::path::Path;
use std::process::ExitCode;
use std::time::Duration;

/// Where a command runs.
pub enum Route {
    /// Open the folder, holding its lock until the command ends.
    Direct(Option<KbLock>),
    /// Go through the service at this `host:port`.
    Service(String),
}

/// Decides where a command runs; `Err` is the message for exit 2.
pub fn route(dir: &Path) -> Result<Route, String> {
    if !dir.join("kb.toml").exists() {
        // Let `Kb::open` say what is wrong with the folder.
        return Ok(Route::Direct(None));
    }
    let me = Holder {
        pid: std::process::id(),
        role: "cli".into(),
        listen: None,
        kb_api: None,
    };
    match KbLock::acquire_waiting(dir, &me, Duration::from_secs(30)) {
        Ok(lock) => Ok(Route::Direct(Some(lock))),
        Err(LockError::Held {
            holder: Some(h), ..
        }) if h.is_service() && h.listen.is_some() => {
            Ok(Route::Service(h.listen.unwrap_or_default()))
        }
        Err(e) => Err(e.to_string()),
    }
}

/// One answer of the service.
pub struct Answer {
    pub status: u16,
    pub body: String,
}

impl Answer {
    /// The `message` of an error answer, or the body.
    pub fn message(&self) -> String {
        serde_json::from_str::<Value>(&self.body)
            .ok()
            .and_then(|v| v.get("message").and_then(Value::as_str).map(str::to_owned))
            .unwrap_or_else(|| self.body.clone())
    }

    /// The `error` code of an error answer.
    pub fn code(&self) -> String {
        serde_json::from_str::<Value>(&self.body)
            .ok()
            .and_then(|v| v.get("error").and_then(Value::as_str).map(str::to_owned))
            .unwrap_or_default()
    }
}

/// Sends one request to the service at `addr`.
pub fn call(
    addr: &str,
    method: &str,
    path: &str,
    content_type: Option<&str>,
    body: Option<Vec<u8>>,
) -> Result<Answer, String> {
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|e| format!("tokio runtime: {e}"))?;
    let url = format!("http://{addr}{path}");
    runtime.block_on(async {
        let client = reqwest::Client::builder()
            .connect_timeout(Duration::from_secs(5))
            .build()
            .map_err(|e| e.to_string())?;
        let method = reqwest::Method::from_bytes(method.as_bytes()).map_err(|e| e.to_string())?;
        let mut req = client.request(method, &url);
        if let Some(ct) = content_type {
            req = req.header(reqwest::header::CONTENT_TYPE, ct);
        }
        if let Some(b) = body {
            req = req.body(b);
        }
        let response = req.send().await.map_err(|e| {
            format!(
                "the `agent serve` holding this KB does not answer at http://{addr} ({e}); is it stuck?"
            )
        })?;
        let status = response.status().as_u16();
        let body = response.text().await.map_err(|e| e.to_string())?;
        Ok(Answer { status, body })
    })
}

/// Prints a 2xx answer's body on stdout (exit 0), or its message on
/// stderr with the exit code `code_of` gives for its status.
pub fn finish(
    command: &str,
    answer: Result<Answer, String>,
    code_of: fn(u16) -> u8,
    reformat: bool,
) -> ExitCode {
    match answer {
        Err(e) => super::super::fail(2, format!("{command}: {e}")),
        Ok(a) if (200..300).contains(&a.status) => {
            if reformat && !a.body.is_empty() {
                println!("{}", pretty(&a.body));
            } else if !a.body.is_empty() {
                println!("{}", a.body.trim_end());
            }
            ExitCode::SUCCESS
        }
        Ok(a) => super::super::fail(code_of(a.status), format!("{command}: {}", a.message())),
    }
}

fn pretty(body: &str) -> String {
    serde_json::from_str::<Value>(body)
        .ok()
        .and_then(|v| serde_json::to_string_pretty(&v).ok())
        .unwrap_or_else(|| body.trim_end().to_owned())
}

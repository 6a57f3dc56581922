//! A blocking KB-API client in Rust, the same framing pykb speaks: for
//! Rust robot programs that want the running service rather than the
//! library, for the benchmark and for tests.
//!
//! The one thing to know: answers and events share one stream; events
//! that arrive while a call waits for its answer are queued and handed
//! out by [`KbApiClient::next_event`], in order.

use super::protocol::{self, END, Reply};
use serde_json::Value;
use std::collections::VecDeque;
use std::io::{Read, Write};
use std::net::{TcpStream, ToSocketAddrs};
use std::time::Duration;

/// Why a call failed.
#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    /// The server answered `error`.
    #[error("{exception}: {message}")]
    Server { exception: String, message: String },
    #[error("KB-API connection: {0}")]
    Io(#[from] std::io::Error),
    #[error("KB-API answer: {0}")]
    Garbage(String),
}

/// One connection to a KB-API server.
#[derive(Debug)]
pub struct KbApiClient {
    stream: TcpStream,
    buf: Vec<u8>,
    events: VecDeque<(String, Value)>,
}

impl KbApiClient {
    /// Connects to `addr` (e.g. `127.0.0.1:6969`).
    pub fn connect(addr: impl ToSocketAddrs) -> Result<Self, ClientError> {
        let stream = TcpStream::connect(addr)?;
        stream.set_nodelay(true)?;
        Ok(Self {
            stream,
            buf: Vec::new(),
            events: VecDeque::new(),
        })
    }

    /// Sends raw bytes (for tests of the framing).
    pub fn send_raw(&mut self, bytes: &[u8]) -> Result<(), ClientError> {
        Ok(self.stream.write_all(bytes)?)
    }

    /// Calls a method and waits for its answer.
    pub fn call(&mut self, method: &str, args: &[Value]) -> Result<Value, ClientError> {
        self.send_raw(protocol::encode_request(method, args).as_bytes())?;
        self.answer()
    }

    /// Waits for the next answer, queueing events that come first.
    pub fn answer(&mut self) -> Result<Value, ClientError> {
        loop {
            match self.read_reply(None)? {
                Some(Reply::Ok(v)) => return Ok(v),
                Some(Reply::Error { exception, message }) => {
                    return Err(ClientError::Server { exception, message });
                }
                Some(Reply::Event { id, content }) => self.events.push_back((id, content)),
                None => return Err(ClientError::Garbage("no answer before the timeout".into())),
            }
        }
    }

    /// The next event (id and content), waiting up to `wait`.
    pub fn next_event(&mut self, wait: Duration) -> Result<Option<(String, Value)>, ClientError> {
        if let Some(e) = self.events.pop_front() {
            return Ok(Some(e));
        }
        match self.read_reply(Some(wait))? {
            Some(Reply::Event { id, content }) => Ok(Some((id, content))),
            Some(other) => Err(ClientError::Garbage(format!(
                "an answer while no call waits: {other:?}"
            ))),
            None => Ok(None),
        }
    }

    fn read_reply(&mut self, wait: Option<Duration>) -> Result<Option<Reply>, ClientError> {
        self.stream.set_read_timeout(wait)?;
        loop {
            if let Some(at) = self
                .buf
                .windows(END.len())
                .position(|w| w == END.as_bytes())
            {
                let frame: Vec<u8> = self.buf.drain(..at + END.len()).collect();
                let text = String::from_utf8_lossy(&frame[..at]).into_owned();
                return protocol::decode_reply(&text)
                    .map(Some)
                    .map_err(ClientError::Garbage);
            }
            let mut chunk = [0u8; 64 * 1024];
            match self.stream.read(&mut chunk) {
                Ok(0) => {
                    return Err(ClientError::Io(std::io::Error::new(
                        std::io::ErrorKind::UnexpectedEof,
                        "the server closed the connection",
                    )));
                }
                Ok(n) => self.buf.extend_from_slice(&chunk[..n]),
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) =>
                {
                    return Ok(None);
                }
                Err(e) => return Err(e.into()),
            }
        }
    }
}

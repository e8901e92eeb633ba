//! Server-Sent Events framing and the raw HTTP response that carries them.
//!
//! The event stream is written by hand on the connection tiny_http hands over with
//! `Request::into_writer`, because tiny_http's own responses buffer a body until it is complete.
//! HTTP/1.1 streams use chunked transfer encoding so that the end of a stream is a zero-length
//! chunk: tiny_http keeps the connection's socket open after our writer is dropped (it waits for
//! a next request on it), so only an explicit end of the response tells the browser to reconnect.

use std::io::{self, Write};

/// A comment line: ignored by `EventSource`, but a write that fails tells us the peer is gone.
pub(super) const KEEP_ALIVE: &str = ": keep-alive\n\n";

/// Frames one message: an optional `event:` name, an optional `id:`, and `data` as `data:` lines.
///
/// `data` may hold line breaks (`\n`, `\r\n` or `\r`); each line becomes its own `data:` field,
/// which `EventSource` joins back with `\n`, so no input can end a message early or forge fields.
pub(super) fn frame(event: Option<&str>, id: Option<&str>, data: &str) -> String {
    let mut out = String::with_capacity(data.len() + 32);
    if let Some(name) = event {
        push_field(&mut out, "event", name);
    }
    if let Some(id) = id {
        push_field(&mut out, "id", id);
    }
    let mut rest = data;
    loop {
        match rest.find(['\r', '\n']) {
            Some(end_idx) => {
                push_field(&mut out, "data", &rest[..end_idx]);
                let skip = if rest[end_idx..].starts_with("\r\n") { 2 } else { 1 };
                rest = &rest[end_idx + skip..];
            }
            None => {
                push_field(&mut out, "data", rest);
                break;
            }
        }
    }
    out.push('\n');
    out
}

/// The `retry:` field: how long `EventSource` waits before reconnecting, in milliseconds.
pub(super) fn retry(retry_ms: u32) -> String {
    format!("retry: {retry_ms}\n\n")
}

/// Appends `name: value\n`, with line breaks in `value` removed (names and ids are one line).
fn push_field(out: &mut String, name: &str, value: &str) {
    out.push_str(name);
    out.push_str(": ");
    out.extend(value.chars().filter(|c| *c != '\r' && *c != '\n'));
    out.push('\n');
}

/// An event-stream response being written on a raw connection.
#[derive(Debug)]
pub(super) struct SseStream<W: Write> {
    inner: W,
    chunked: bool,
}

impl<W: Write> SseStream<W> {
    /// Writes the status line and headers. `chunked` is for HTTP/1.1 peers; an HTTP/1.0 peer gets
    /// a body delimited by the end of the connection.
    pub(super) fn start(mut inner: W, chunked: bool) -> io::Result<Self> {
        let head = if chunked {
            "HTTP/1.1 200 OK\r\nTransfer-Encoding: chunked\r\n"
        } else {
            "HTTP/1.0 200 OK\r\n"
        };
        inner.write_all(head.as_bytes())?;
        inner.write_all(
            b"Content-Type: text/event-stream; charset=utf-8\r\n\
              Cache-Control: no-cache, no-store\r\n\
              Connection: close\r\n\
              X-Accel-Buffering: no\r\n\
              X-Content-Type-Options: nosniff\r\n\
              \r\n",
        )?;
        inner.flush()?;
        Ok(Self { inner, chunked })
    }

    /// Writes `text` as one chunk, without flushing. Empty text writes nothing: a zero-length
    /// chunk would end the response.
    pub(super) fn write(&mut self, text: &str) -> io::Result<()> {
        if text.is_empty() {
            return Ok(());
        }
        if self.chunked {
            write!(self.inner, "{:x}\r\n", text.len())?;
            self.inner.write_all(text.as_bytes())?;
            self.inner.write_all(b"\r\n")
        } else {
            self.inner.write_all(text.as_bytes())
        }
    }

    /// Pushes what was written to the peer.
    pub(super) fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }

    /// Ends the response (the last chunk), so the browser closes the connection and reconnects.
    pub(super) fn finish(mut self) -> io::Result<W> {
        if self.chunked {
            self.inner.write_all(b"0\r\n\r\n")?;
        }
        self.inner.flush()?;
        Ok(self.inner)
    }
}

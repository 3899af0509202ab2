//! The socket feed: one policy client over TCP, line-delimited JSON (docs/streaming.md).
//!
//! A reader thread parses the client's lines into [`FeedEvent`]s; a writer thread sends the
//! replies, so the control loop never waits on the socket.

use super::source::{ChunkFeed, FeedEvent, Reply, StreamError, StreamSettings};
use super::wire::{self, Message};
use crate::stream::chunk::Arrival;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// Longest line accepted from the client (bytes): a chunk of a few hundred samples fits.
pub(crate) const MAX_LINE: usize = 1 << 20;

/// A listening stream socket, before its client connects.
pub struct StreamListener {
    listener: TcpListener,
    addr: String,
}

impl StreamListener {
    /// Binds `addr` (e.g. `127.0.0.1:30300`, or port 0 for any free port).
    pub fn bind(addr: &str) -> Result<StreamListener, StreamError> {
        let fail = |e: std::io::Error| StreamError::Socket {
            addr: addr.to_string(),
            message: e.to_string(),
        };
        let listener = TcpListener::bind(addr).map_err(fail)?;
        Ok(StreamListener {
            listener,
            addr: addr.to_string(),
        })
    }

    /// The bound address (with the port chosen for port 0).
    pub fn local_addr(&self) -> Result<SocketAddr, StreamError> {
        self.listener.local_addr().map_err(|e| StreamError::Socket {
            addr: self.addr.clone(),
            message: e.to_string(),
        })
    }

    /// Waits up to `wait` for the client and starts the reader and writer threads.
    pub fn accept(self, wait: Duration) -> Result<TcpFeed, StreamError> {
        let fail = |message: String| StreamError::Socket {
            addr: self.addr.clone(),
            message,
        };
        self.listener
            .set_nonblocking(true)
            .map_err(|e| fail(e.to_string()))?;
        let deadline = Instant::now() + wait;
        let stream = loop {
            match self.listener.accept() {
                Ok((s, _)) => break s,
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                    if Instant::now() >= deadline {
                        return Err(fail(format!(
                            "no client connected within {:.1} s",
                            wait.as_secs_f64()
                        )));
                    }
                    std::thread::sleep(Duration::from_millis(5));
                }
                Err(e) => return Err(fail(e.to_string())),
            }
        };
        TcpFeed::start(stream).map_err(|e| fail(e.to_string()))
    }
}

/// The feed of a connected client.
pub struct TcpFeed {
    rx: mpsc::Receiver<FeedEvent>,
    tx: Option<mpsc::Sender<String>>,
    writer: Option<std::thread::JoinHandle<()>>,
}

impl TcpFeed {
    /// Starts the threads on a connected stream.
    pub fn start(stream: TcpStream) -> std::io::Result<TcpFeed> {
        stream.set_nonblocking(false)?;
        stream.set_nodelay(true)?;
        let mut writer = stream.try_clone()?;
        let (event_tx, rx) = mpsc::channel();
        let (tx, line_rx) = mpsc::channel::<String>();
        std::thread::spawn(move || {
            let mut reader = BufReader::new(stream);
            let mut line = Vec::new();
            loop {
                line.clear();
                let n = match Read::by_ref(&mut reader)
                    .take(MAX_LINE as u64 + 1)
                    .read_until(b'\n', &mut line)
                {
                    Ok(n) => n,
                    Err(_) => break,
                };
                if n == 0 {
                    break;
                }
                let event = if line.len() > MAX_LINE {
                    // Skip the rest of the long line.
                    let mut rest = Vec::new();
                    let _ = reader.read_until(b'\n', &mut rest);
                    FeedEvent::Refused {
                        seq: None,
                        message: format!("line longer than {MAX_LINE} bytes"),
                    }
                } else {
                    let text = String::from_utf8_lossy(&line);
                    let text = text.trim();
                    if text.is_empty() {
                        continue;
                    }
                    match wire::parse_line(text) {
                        Ok(Message::Chunk { seq, chunk, .. }) => FeedEvent::Chunk { seq, chunk },
                        Ok(Message::End { .. }) => FeedEvent::End,
                        Err(e) => FeedEvent::Refused {
                            seq: e.seq(),
                            message: e.to_string(),
                        },
                    }
                };
                if event_tx.send(event).is_err() {
                    break;
                }
            }
        });
        let writer_thread = std::thread::spawn(move || {
            for mut line in line_rx {
                line.push('\n');
                if writer.write_all(line.as_bytes()).is_err() {
                    break;
                }
            }
        });
        Ok(TcpFeed {
            rx,
            tx: Some(tx),
            writer: Some(writer_thread),
        })
    }
}

impl ChunkFeed for TcpFeed {
    fn poll(&mut self, _t: f64, out: &mut Vec<FeedEvent>) {
        out.extend(self.rx.try_iter());
    }

    fn reply(&mut self, reply: &Reply, settings: &StreamSettings) {
        let line = match reply {
            Reply::Hello { time } => {
                wire::hello_line(*time, &settings.fields, settings.timeout, settings.blend)
            }
            Reply::Ack { seq, time, arrival } => match arrival {
                Arrival::OnTime => wire::ack_line(*seq, *time, "on_time", None),
                Arrival::Late { by } => wire::ack_line(*seq, *time, "late", Some(*by)),
                Arrival::Dropped => wire::ack_line(*seq, *time, "dropped", None),
            },
            Reply::Error { seq, time, message } => wire::error_line(*seq, *time, message),
            Reply::Stop { time, reason } => wire::stop_line(*time, reason),
        };
        // The client may be gone; the watchdog handles a silent stream.
        if let Some(tx) = &self.tx {
            let _ = tx.send(line);
        }
    }
}

impl Drop for TcpFeed {
    fn drop(&mut self) {
        // Let the writer send the last lines (the stop message) before the process exits.
        self.tx = None;
        if let Some(w) = self.writer.take() {
            let _ = w.join();
        }
    }
}

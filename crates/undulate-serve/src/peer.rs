//! Noticing a client that went away while its request is being solved.
//!
//! hyper does not read an HTTP/1 connection while a handler runs, so it does not see the client
//! close it; the handler's future would run to the end. [`Peer`] is the connection's socket (its
//! descriptor, recorded as the connection's `ConnectInfo` when it is accepted), and
//! [`unless_gone`] peeks at it every [`POLL`] while a job runs: end of stream or a reset means the
//! client left, and the job's cancel flag goes up. Peeking reads nothing, so a pipelined next
//! request is left for hyper.

use crate::error::ApiError;
use crate::pool::Ticket;
use axum::extract::connect_info::Connected;
use axum::serve::IncomingStream;
use std::future::Future;
use std::time::Duration;
use tokio::net::TcpListener;

/// How often a running request looks at its client.
pub const POLL: Duration = Duration::from_millis(25);

/// The socket a request came in on.
#[derive(Debug, Clone, Copy)]
pub struct Peer {
    #[cfg(unix)]
    fd: std::os::fd::RawFd,
}

impl Connected<IncomingStream<'_, TcpListener>> for Peer {
    fn connect_info(stream: IncomingStream<'_, TcpListener>) -> Self {
        #[cfg(unix)]
        {
            use std::os::fd::AsRawFd;
            Peer {
                fd: stream.io().as_raw_fd(),
            }
        }
        #[cfg(not(unix))]
        {
            let _ = stream;
            Peer {}
        }
    }
}

impl Peer {
    /// Whether the client has closed or reset the connection. The descriptor is the live
    /// connection's: a request's handler runs only while hyper holds the connection open.
    pub fn gone(&self) -> bool {
        #[cfg(unix)]
        {
            let mut b = [0u8; 1];
            // SAFETY: a one-byte buffer we own; MSG_PEEK leaves the data in the socket.
            let n = unsafe {
                libc::recv(
                    self.fd,
                    b.as_mut_ptr().cast(),
                    1,
                    libc::MSG_PEEK | libc::MSG_DONTWAIT,
                )
            };
            if n == 0 {
                return true;
            }
            if n < 0 {
                let e = std::io::Error::last_os_error();
                return !matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::Interrupted
                );
            }
            false
        }
        #[cfg(not(unix))]
        {
            false
        }
    }
}

/// Awaits `job`, cancelling its ticket if the client goes away meanwhile (the job then ends at
/// its next check and answers 409, which nobody reads).
pub async fn unless_gone<T>(
    job: impl Future<Output = Result<T, ApiError>>,
    peer: Option<Peer>,
    ticket: &Ticket,
) -> Result<T, ApiError> {
    let Some(peer) = peer else {
        return job.await;
    };
    tokio::pin!(job);
    let mut tick = tokio::time::interval(POLL);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    loop {
        tokio::select! {
            r = &mut job => return r,
            _ = tick.tick(), if !ticket.cancelled() => {
                if peer.gone() {
                    ticket.cancel();
                }
            }
        }
    }
}

//! The I/O shell: a transport task per link that moves bytes between a socket (or serial port)
//! and two channels, so the event loops only ever wait on cancel-safe channel reads.

use std::io::{Read, Write};
use std::net::{IpAddr, Ipv4Addr, Ipv6Addr, SocketAddr};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use thiserror::Error;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpStream, UdpSocket};
use tokio::sync::mpsc;

use super::address::Address;

/// Frames waiting to be sent; beyond this a slow link drops them (and the daemon's periodic
/// messages repeat anyway).
const OUTBOUND_CAPACITY: usize = 1024;
/// Received chunks waiting for the event loop. Datagrams beyond it are dropped and counted
/// (the kernel would drop them anyway, uncounted); stream transports wait instead (TCP and
/// serial push back on the sender, and a byte stream with holes loses more than it drops).
const INBOUND_CAPACITY: usize = 1024;
/// Largest UDP datagram.
const DATAGRAM_MAX: usize = 65_536;
/// Reconnect backoff of stream transports.
const BACKOFF_FIRST: Duration = Duration::from_millis(500);
const BACKOFF_MAX: Duration = Duration::from_secs(5);
const CONNECT_TIMEOUT: Duration = Duration::from_secs(5);
/// How long a serial read blocks before the thread checks for frames to write.
const SERIAL_POLL: Duration = Duration::from_millis(5);

/// A link that cannot be opened.
#[derive(Debug, Error)]
pub enum LinkError {
    /// The host does not resolve.
    #[error("cannot resolve {address}: {source}")]
    Resolve {
        /// The address.
        address: String,
        /// Why.
        source: std::io::Error,
    },
    /// Binding the UDP socket failed (port in use, no permission, no such interface).
    #[error("cannot bind {address}: {source}")]
    Bind {
        /// The address.
        address: String,
        /// Why.
        source: std::io::Error,
    },
}

/// Something the transport task hands to the event loop.
#[derive(Debug)]
pub enum Inbound {
    /// Bytes received: one datagram, or the next chunk of a stream.
    Data(Vec<u8>),
    /// A stream transport connected (to this peer).
    Connected(String),
    /// A stream transport lost its connection.
    Disconnected(String),
}

/// An open link: the channels to and from its transport task.
#[derive(Debug)]
pub struct Link {
    inbound: mpsc::Receiver<Inbound>,
    outbound: mpsc::Sender<Vec<u8>>,
    datagram: bool,
    description: String,
    dropped: u64,
    inbound_dropped: Arc<AtomicU64>,
    foreign_sources: Arc<AtomicU64>,
}

async fn resolve(host: &str, port: u16, text: &str) -> Result<SocketAddr, LinkError> {
    let mut found = tokio::net::lookup_host((host, port))
        .await
        .map_err(|source| LinkError::Resolve {
            address: text.to_string(),
            source,
        })?;
    found.next().ok_or_else(|| LinkError::Resolve {
        address: text.to_string(),
        source: std::io::Error::new(std::io::ErrorKind::NotFound, "no address"),
    })
}

impl Link {
    /// Opens `address`: binds UDP sockets now (an error is a configuration error), starts
    /// connecting stream transports in the background (they retry forever).
    pub async fn open(address: &Address) -> Result<Link, LinkError> {
        let (inbound_tx, inbound) = mpsc::channel(INBOUND_CAPACITY);
        let (outbound, outbound_rx) = mpsc::channel(OUTBOUND_CAPACITY);
        let text = address.to_string();
        let inbound_dropped = Arc::new(AtomicU64::new(0));
        let foreign_sources = Arc::new(AtomicU64::new(0));
        let description = match address {
            Address::UdpIn { host, port } => {
                let local = resolve(host, *port, &text).await?;
                let socket = UdpSocket::bind(local)
                    .await
                    .map_err(|source| LinkError::Bind {
                        address: text.clone(),
                        source,
                    })?;
                let bound = socket.local_addr().unwrap_or(local);
                let drops = Arc::clone(&inbound_dropped);
                let foreign = Arc::clone(&foreign_sources);
                tokio::spawn(udp_task(
                    socket,
                    None,
                    inbound_tx,
                    outbound_rx,
                    drops,
                    foreign,
                ));
                Address::UdpIn {
                    host: bound.ip().to_string(),
                    port: bound.port(),
                }
                .to_string()
            }
            Address::UdpOut { host, port } => {
                let peer = resolve(host, *port, &text).await?;
                let local_ip = match (peer.ip(), peer.ip().is_loopback()) {
                    (IpAddr::V4(_), true) => IpAddr::V4(Ipv4Addr::LOCALHOST),
                    (IpAddr::V4(_), false) => IpAddr::V4(Ipv4Addr::UNSPECIFIED),
                    (IpAddr::V6(_), true) => IpAddr::V6(Ipv6Addr::LOCALHOST),
                    (IpAddr::V6(_), false) => IpAddr::V6(Ipv6Addr::UNSPECIFIED),
                };
                let socket = UdpSocket::bind(SocketAddr::new(local_ip, 0))
                    .await
                    .map_err(|source| LinkError::Bind {
                        address: text.clone(),
                        source,
                    })?;
                let drops = Arc::clone(&inbound_dropped);
                let foreign = Arc::clone(&foreign_sources);
                tokio::spawn(udp_task(
                    socket,
                    Some(peer),
                    inbound_tx,
                    outbound_rx,
                    drops,
                    foreign,
                ));
                text
            }
            Address::TcpOut { host, port } => {
                tokio::spawn(tcp_task(host.clone(), *port, inbound_tx, outbound_rx));
                text
            }
            Address::Serial { device, baud } => {
                let (device, baud) = (device.clone(), *baud);
                std::thread::spawn(move || serial_thread(&device, baud, inbound_tx, outbound_rx));
                text
            }
        };
        Ok(Link {
            inbound,
            outbound,
            datagram: address.is_datagram(),
            description,
            dropped: 0,
            inbound_dropped,
            foreign_sources,
        })
    }

    /// The address, with the port actually bound for `udpin:...:0`.
    pub fn description(&self) -> &str {
        &self.description
    }

    /// Whether received data are whole datagrams.
    pub fn is_datagram(&self) -> bool {
        self.datagram
    }

    /// The next thing received; `None` once the transport has stopped. Cancel-safe.
    pub async fn recv(&mut self) -> Option<Inbound> {
        self.inbound.recv().await
    }

    /// Queues one frame; drops it (counted) if the transport is that far behind.
    pub fn send(&mut self, frame: Vec<u8>) {
        if self.outbound.try_send(frame).is_err() {
            self.dropped += 1;
        }
    }

    /// Frames dropped because the transport could not keep up.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Datagrams received but dropped because the event loop had not taken the earlier ones.
    pub fn inbound_dropped(&self) -> u64 {
        self.inbound_dropped.load(Ordering::Relaxed)
    }

    /// `udpout`: datagrams from hosts other than the destination, dropped unread. (The socket
    /// of a `udpout` to another host is bound on every interface so the replies can come back;
    /// without this filter anyone could feed it.)
    pub fn foreign_source_datagrams(&self) -> u64 {
        self.foreign_sources.load(Ordering::Relaxed)
    }
}

/// How long a udpin peer keeps receiving our frames after it last spoke.
const PEER_TIMEOUT: Duration = Duration::from_secs(5);
/// Most udpin peers answered at once.
const MAX_PEERS: usize = 8;

/// The peers a udpin socket answers: every sender heard within [`PEER_TIMEOUT`], newest
/// first, so a ground station and the daemon can both talk to one simulated vehicle. With a
/// single sender this is "answer the last sender".
#[derive(Debug, Default)]
struct Peers {
    recent: Vec<(SocketAddr, tokio::time::Instant)>,
}

impl Peers {
    fn heard(&mut self, from: SocketAddr) {
        self.recent.retain(|(peer, _)| *peer != from);
        self.recent.insert(0, (from, tokio::time::Instant::now()));
        self.recent.truncate(MAX_PEERS);
    }

    fn current(&mut self) -> impl Iterator<Item = SocketAddr> + '_ {
        let now = tokio::time::Instant::now();
        // The newest peer is kept even when silent, so a lone peer always gets our frames.
        let mut first = true;
        self.recent.retain(|(_, at)| {
            let keep = first || now.duration_since(*at) < PEER_TIMEOUT;
            first = false;
            keep
        });
        self.recent.iter().map(|(peer, _)| *peer)
    }
}

async fn udp_task(
    socket: UdpSocket,
    fixed_peer: Option<SocketAddr>,
    inbound: mpsc::Sender<Inbound>,
    mut outbound: mpsc::Receiver<Vec<u8>>,
    inbound_dropped: Arc<AtomicU64>,
    foreign_sources: Arc<AtomicU64>,
) {
    let mut buffer = vec![0u8; DATAGRAM_MAX];
    // udpin answers whoever spoke recently; udpout always talks to its destination.
    let mut peers = Peers::default();
    loop {
        tokio::select! {
            received = socket.recv_from(&mut buffer) => match received {
                Ok((n, from)) => {
                    match fixed_peer {
                        None => peers.heard(from),
                        // Replies may come from another port of the destination (a router's
                        // endpoint), never from another host.
                        Some(peer) if peer.ip() != from.ip() => {
                            foreign_sources.fetch_add(1, Ordering::Relaxed);
                            continue;
                        }
                        Some(_) => {}
                    }
                    match inbound.try_send(Inbound::Data(buffer[..n].to_vec())) {
                        Ok(()) => {}
                        Err(mpsc::error::TrySendError::Full(_)) => {
                            inbound_dropped.fetch_add(1, Ordering::Relaxed);
                        }
                        Err(mpsc::error::TrySendError::Closed(_)) => return,
                    }
                }
                Err(error) => {
                    tracing::debug!("udp receive: {error}");
                    tokio::time::sleep(Duration::from_millis(10)).await;
                }
            },
            frame = outbound.recv() => match frame {
                Some(frame) => {
                    let targets: Vec<SocketAddr> = match fixed_peer {
                        Some(peer) => vec![peer],
                        None => peers.current().collect(),
                    };
                    for peer in targets {
                        if let Err(error) = socket.send_to(&frame, peer).await {
                            tracing::debug!("udp send to {peer}: {error}");
                        }
                    }
                }
                None => return,
            },
        }
    }
}

/// Waits out a backoff, discarding frames queued meanwhile. `false` once the link is closed.
async fn backoff(delay: Duration, outbound: &mut mpsc::Receiver<Vec<u8>>) -> bool {
    let sleep = tokio::time::sleep(delay);
    tokio::pin!(sleep);
    loop {
        tokio::select! {
            _ = &mut sleep => return true,
            frame = outbound.recv() => if frame.is_none() { return false },
        }
    }
}

async fn tcp_task(
    host: String,
    port: u16,
    inbound: mpsc::Sender<Inbound>,
    mut outbound: mpsc::Receiver<Vec<u8>>,
) {
    let mut delay = BACKOFF_FIRST;
    let mut buffer = vec![0u8; DATAGRAM_MAX];
    loop {
        let attempt =
            tokio::time::timeout(CONNECT_TIMEOUT, TcpStream::connect((host.as_str(), port))).await;
        match attempt {
            Ok(Ok(stream)) => {
                delay = BACKOFF_FIRST;
                let peer = stream
                    .peer_addr()
                    .map_or_else(|_| format!("{host}:{port}"), |a| a.to_string());
                if inbound.send(Inbound::Connected(peer)).await.is_err() {
                    return;
                }
                let (mut reader, mut writer) = stream.into_split();
                let reason = loop {
                    tokio::select! {
                        read = reader.read(&mut buffer) => match read {
                            Ok(0) => break "closed by peer".to_string(),
                            Ok(n) => {
                                if inbound.send(Inbound::Data(buffer[..n].to_vec())).await.is_err() {
                                    return;
                                }
                            }
                            Err(error) => break error.to_string(),
                        },
                        frame = outbound.recv() => match frame {
                            Some(frame) => {
                                if let Err(error) = writer.write_all(&frame).await {
                                    break error.to_string();
                                }
                            }
                            None => return,
                        },
                    }
                };
                if inbound.send(Inbound::Disconnected(reason)).await.is_err() {
                    return;
                }
            }
            Ok(Err(error)) => tracing::debug!("tcp connect {host}:{port}: {error}"),
            Err(_) => tracing::debug!("tcp connect {host}:{port}: timed out"),
        }
        if !backoff(delay, &mut outbound).await {
            return;
        }
        delay = (delay * 2).min(BACKOFF_MAX);
    }
}

/// Blocking serial I/O on its own thread: short read timeouts, writes in between.
fn serial_thread(
    device: &str,
    baud: u32,
    inbound: mpsc::Sender<Inbound>,
    mut outbound: mpsc::Receiver<Vec<u8>>,
) {
    let mut delay = BACKOFF_FIRST;
    let mut buffer = vec![0u8; 4096];
    loop {
        match serialport::new(device, baud).timeout(SERIAL_POLL).open() {
            Ok(mut port) => {
                delay = BACKOFF_FIRST;
                if inbound
                    .blocking_send(Inbound::Connected(device.to_string()))
                    .is_err()
                {
                    return;
                }
                let reason = loop {
                    match port.read(&mut buffer) {
                        Ok(0) => {}
                        Ok(n) => {
                            if inbound
                                .blocking_send(Inbound::Data(buffer[..n].to_vec()))
                                .is_err()
                            {
                                return;
                            }
                        }
                        Err(error) if error.kind() == std::io::ErrorKind::TimedOut => {}
                        Err(error) => break error.to_string(),
                    }
                    let mut failed = None;
                    loop {
                        match outbound.try_recv() {
                            Ok(frame) => {
                                if let Err(error) = port.write_all(&frame) {
                                    failed = Some(error.to_string());
                                    break;
                                }
                            }
                            Err(mpsc::error::TryRecvError::Empty) => break,
                            Err(mpsc::error::TryRecvError::Disconnected) => return,
                        }
                    }
                    if let Some(reason) = failed {
                        break reason;
                    }
                };
                if inbound
                    .blocking_send(Inbound::Disconnected(reason))
                    .is_err()
                {
                    return;
                }
            }
            Err(error) => tracing::warn!("cannot open serial port {device}: {error}"),
        }
        std::thread::sleep(delay);
        while let Ok(_discarded) = outbound.try_recv() {}
        if outbound.is_closed() || inbound.is_closed() {
            return;
        }
        delay = (delay * 2).min(BACKOFF_MAX);
    }
}

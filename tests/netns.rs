//! Hosts as Linux network namespaces, for the split deploy over a real network stack (root only;
//! CI runs as root).
//!
//! [`Split::create`] makes three "hosts", `vitastar-<pid>-<n>-{router,gpu,robot}`, each with its
//! own network namespace and its own mount namespace with a private tmpfs on `/dev/shm` (held by
//! one small process per host), so Zenoh's shared memory cannot carry messages between hosts:
//! everything the robot exchanges crosses its link. The links are veth pairs:
//!
//! ```text
//!  test process (host) ── vsh<n> 10.213.<n>.1/30 ═══ h0 10.213.<n>.2  [router]
//!  [gpu]   r0 10.214.1.2/24 ═══ g0 10.214.1.1  [router]     (unshaped)
//!  [robot] r0 10.214.2.2/24 ═══ b0 10.214.2.1  [router]     the robot link: tc tbf both ways
//! ```
//!
//! The router namespace forwards IP between the gpu and robot subnets. This kernel has no
//! `netem`: the robot link's rate is real (`tc tbf` on both ends), its latency and loss come
//! from a user-space TCP [`Relay`] in the robot namespace that every robot-side Zenoh session
//! goes through. The relay delays each direction by half the round trip and emulates a lost
//! segment as a stall of the stream (two round trips, TCP's tail-loss probe): it cannot make
//! the real TCP senders back off, so the congestion response to loss is not emulated. A link
//! outage is the robot link's veth going down ([`Split::link_down`]): the kernel drops every
//! packet, TCP retransmits, and Zenoh's lease (10 s) closes sessions on longer outages.
//!
//! Everything is removed when the [`Split`] is dropped (also on panic): the processes in the
//! namespaces are killed, the namespaces and their links deleted. Leftovers of a run that was
//! killed (namespaces whose creating process is gone) are removed by the next
//! [`Split::create`].

use std::io::{Read, Write};
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, mpsc};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};

use crate::{Proc, bin_path, maps_dir, wait_until};

/// The robot link: rate, round trip and loss.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkProfile {
    pub name: &'static str,
    /// Rate each way in Mbit/s (`tc tbf`); `None`: unshaped (the veth's own speed).
    pub rate_mbit: Option<u32>,
    /// Round-trip time added by the relay, milliseconds (half each way).
    pub rtt_ms: u32,
    /// Probability that a TCP segment (1448 bytes) is lost, emulated as a stall.
    pub loss: f64,
}

/// No shaping, no added delay: the veth and the relay alone.
pub const UNSHAPED: LinkProfile = LinkProfile {
    name: "unshaped",
    rate_mbit: None,
    rtt_ms: 0,
    loss: 0.0,
};
/// A good lab Wi-Fi: 50 Mbit/s, 10 ms round trip, 0.5 % loss.
pub const WIFI: LinkProfile = LinkProfile {
    name: "50mbit-10ms",
    rate_mbit: Some(50),
    rtt_ms: 10,
    loss: 0.005,
};
/// A bad Wi-Fi: 10 Mbit/s, 40 ms round trip, 2 % loss.
pub const BAD_WIFI: LinkProfile = LinkProfile {
    name: "10mbit-40ms",
    rate_mbit: Some(10),
    rtt_ms: 40,
    loss: 0.02,
};

/// One of the three hosts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Host {
    Router,
    Gpu,
    Robot,
}

impl Host {
    fn suffix(self) -> &'static str {
        match self {
            Host::Router => "router",
            Host::Gpu => "gpu",
            Host::Robot => "robot",
        }
    }
}

/// The router's address on the gpu link (gpu-side services connect here).
pub const ROUTER_GPU_ADDR: &str = "10.214.1.1";
/// The router's address on the robot link.
pub const ROUTER_ROBOT_ADDR: &str = "10.214.2.1";
/// The robot's address on its link.
pub const ROBOT_ADDR: &str = "10.214.2.2";
/// The robot's link device, in the robot namespace.
pub const ROBOT_DEV: &str = "r0";

/// Runs `ip ARGS`, failing with its stderr.
fn ip(args: &[&str]) -> anyhow::Result<()> {
    let out = Command::new("ip")
        .args(args)
        .output()
        .context("cannot run ip (iproute2)")?;
    if !out.status.success() {
        bail!(
            "ip {}: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    Ok(())
}

fn in_ns(ns: &str, cmd: &[&str]) -> anyhow::Result<()> {
    let mut a = vec!["netns", "exec", ns];
    a.extend_from_slice(cmd);
    ip(&a)
}

/// Whether this process may create namespaces, veth pairs and tbf qdiscs (root with iproute2
/// and a kernel that has them). The error says what is missing.
pub fn check_support() -> anyhow::Result<()> {
    // SAFETY: geteuid has no preconditions.
    if unsafe { libc::geteuid() } != 0 {
        bail!("the split harness needs root (network namespaces, veth pairs, tc)");
    }
    let ns = format!("vitastar-{}-probe", std::process::id());
    let _ = ip(&["netns", "del", &ns]);
    ip(&["netns", "add", &ns])?;
    let r = (|| {
        in_ns(
            &ns,
            &[
                "ip", "link", "add", "p0", "type", "veth", "peer", "name", "p1",
            ],
        )?;
        in_ns(
            &ns,
            &[
                "tc", "qdisc", "add", "dev", "p0", "root", "tbf", "rate", "10mbit", "burst",
                "16kb", "latency", "50ms",
            ],
        )
    })();
    let _ = ip(&["netns", "del", &ns]);
    r.context("the kernel or iproute2 lacks veth or tc tbf")
}

/// The namespaces of earlier runs whose creating process is gone: their processes killed, the
/// namespaces deleted.
pub fn remove_leftovers() {
    let Ok(out) = Command::new("ip").args(["netns", "list"]).output() else {
        return;
    };
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        let name = line.split_whitespace().next().unwrap_or("");
        let Some(rest) = name.strip_prefix("vitastar-") else {
            continue;
        };
        let Some(pid) = rest.split('-').next().and_then(|p| p.parse::<u32>().ok()) else {
            continue;
        };
        if pid != std::process::id() && !Path::new(&format!("/proc/{pid}")).exists() {
            kill_all_in(name);
            let _ = ip(&["netns", "del", name]);
        }
    }
}

/// SIGKILL to every process in namespace `ns`.
fn kill_all_in(ns: &str) {
    let Ok(out) = Command::new("ip").args(["netns", "pids", ns]).output() else {
        return;
    };
    for pid in String::from_utf8_lossy(&out.stdout).split_whitespace() {
        if let Ok(pid) = pid.parse::<i32>() {
            // SAFETY: kill(2) on a pid listed in one of our own namespaces.
            unsafe {
                libc::kill(pid, libc::SIGKILL);
            }
        }
    }
}

/// Three hosts as namespaces (see the module docs). Dropping it removes everything.
pub struct Split {
    /// `vitastar-<pid>-<n>`.
    pub tag: String,
    /// `n`, the index of the test process's link (10.213.n.0/30).
    pub index: u8,
    holders: Vec<(Host, Proc)>,
    relays: Mutex<Vec<Relay>>,
    dir: PathBuf,
    host_dev: String,
}

impl Split {
    /// Creates the namespaces, links and private `/dev/shm`s, with the robot link shaped to
    /// `link`'s rate (the relay, started with [`Split::relay`], adds its latency and loss).
    /// Logs of the processes go to `dir`.
    pub fn create(link: &LinkProfile, dir: &Path) -> anyhow::Result<Split> {
        static LOCK: Mutex<()> = Mutex::new(());
        let _guard = LOCK.lock().unwrap_or_else(|e| e.into_inner());
        check_support()?;
        remove_leftovers();
        // A free index for this process's link from the host.
        let pid = std::process::id();
        let (index, host_dev) = (1..=250u8)
            .map(|i| (i, format!("vsh{i}")))
            .find(|(i, dev)| {
                !Path::new("/sys/class/net").join(dev).exists()
                    && !Path::new(&format!("/run/netns/vitastar-{pid}-{i}-router")).exists()
            })
            .context("no free index for the host link (250 in use)")?;
        let tag = format!("vitastar-{pid}-{index}");
        let mut split = Split {
            tag,
            index,
            holders: Vec::new(),
            relays: Mutex::new(Vec::new()),
            dir: dir.to_path_buf(),
            host_dev,
        };
        split.build(link)?;
        Ok(split)
    }

    /// The namespace of a host.
    pub fn ns(&self, host: Host) -> String {
        format!("{}-{}", self.tag, host.suffix())
    }

    /// The router's address as seen from the test process.
    pub fn router_host_addr(&self) -> String {
        format!("10.213.{}.2", self.index)
    }

    fn build(&mut self, link: &LinkProfile) -> anyhow::Result<()> {
        let (r, g, b) = (
            self.ns(Host::Router),
            self.ns(Host::Gpu),
            self.ns(Host::Robot),
        );
        for ns in [&r, &g, &b] {
            ip(&["netns", "add", ns])?;
            in_ns(ns, &["ip", "link", "set", "lo", "up"])?;
        }
        let n = self.index;
        // The test process's link to the router.
        ip(&[
            "link",
            "add",
            &self.host_dev,
            "type",
            "veth",
            "peer",
            "name",
            "h0",
            "netns",
            &r,
        ])?;
        ip(&[
            "addr",
            "add",
            &format!("10.213.{n}.1/30"),
            "dev",
            &self.host_dev,
        ])?;
        ip(&["link", "set", &self.host_dev, "up"])?;
        in_ns(
            &r,
            &[
                "ip",
                "addr",
                "add",
                &format!("10.213.{n}.2/30"),
                "dev",
                "h0",
            ],
        )?;
        in_ns(&r, &["ip", "link", "set", "h0", "up"])?;
        // gpu and robot links.
        for (ns, dev, ours, theirs) in [
            (&g, "g0", ROUTER_GPU_ADDR, "10.214.1.2"),
            (&b, "b0", ROUTER_ROBOT_ADDR, ROBOT_ADDR),
        ] {
            in_ns(
                &r,
                &[
                    "ip", "link", "add", dev, "type", "veth", "peer", "name", "r0", "netns", ns,
                ],
            )?;
            in_ns(
                &r,
                &["ip", "addr", "add", &format!("{ours}/24"), "dev", dev],
            )?;
            in_ns(&r, &["ip", "link", "set", dev, "up"])?;
            in_ns(
                ns,
                &["ip", "addr", "add", &format!("{theirs}/24"), "dev", "r0"],
            )?;
            in_ns(ns, &["ip", "link", "set", "r0", "up"])?;
            in_ns(ns, &["ip", "route", "add", "default", "via", ours])?;
        }
        in_ns(&r, &["sysctl", "-q", "-w", "net.ipv4.ip_forward=1"])?;
        if let Some(mbit) = link.rate_mbit {
            // A burst of 10 ms at the rate (at least 10 full frames), a queue of 100 ms.
            let burst = (mbit as u64 * 1_000_000 / 8 / 100).max(15_140);
            for (ns, dev) in [(&r, "b0"), (&b, "r0")] {
                in_ns(
                    ns,
                    &[
                        "tc",
                        "qdisc",
                        "add",
                        "dev",
                        dev,
                        "root",
                        "tbf",
                        "rate",
                        &format!("{mbit}mbit"),
                        "burst",
                        &burst.to_string(),
                        "latency",
                        "100ms",
                    ],
                )?;
            }
        }
        // One holder process per host: its mount namespace has a private /dev/shm.
        for host in [Host::Router, Host::Gpu, Host::Robot] {
            let ns = self.ns(host);
            let args: Vec<String> = [
                "netns",
                "exec",
                &ns,
                "unshare",
                "-m",
                "--propagation",
                "private",
                "sh",
                "-c",
                "mount -t tmpfs -o size=1g,mode=1777 vitastar-shm /dev/shm && echo shm-ready && exec sleep 100000",
            ]
            .map(String::from)
            .to_vec();
            let p = Proc::spawn(
                &format!("host-{}", host.suffix()),
                Path::new("ip"),
                &args,
                &[],
                &self.dir,
            )?;
            if !wait_until(Duration::from_secs(10), || p.log().contains("shm-ready")) {
                bail!("{ns}: no private /dev/shm: {}", p.log());
            }
            self.holders.push((host, p));
        }
        Ok(())
    }

    fn holder_pid(&self, host: Host) -> u32 {
        self.holders
            .iter()
            .find(|(h, _)| *h == host)
            .and_then(|(_, p)| p.pid())
            .expect("host holder running")
    }

    /// The `nsenter` arguments that run a program on `host` (its network namespace and its
    /// mount namespace, with the private /dev/shm).
    pub fn enter_args(&self, host: Host, program: &Path, args: &[String]) -> Vec<String> {
        let mut a = vec![
            "--target".to_string(),
            self.holder_pid(host).to_string(),
            "--mount".into(),
            "--net".into(),
            "--".into(),
            program.display().to_string(),
        ];
        a.extend(args.iter().cloned());
        a
    }

    /// Starts `program args` on `host`, logging to `<dir>/<name>.log`; killed when dropped.
    pub fn spawn(
        &self,
        host: Host,
        name: &str,
        program: &Path,
        args: &[String],
        envs: &[(&str, &str)],
    ) -> anyhow::Result<Proc> {
        Proc::spawn(
            name,
            Path::new("nsenter"),
            &self.enter_args(host, program, args),
            envs,
            &self.dir,
        )
    }

    /// Starts a [`Relay`] in the robot namespace from `listen` to `upstream`, with `link`'s
    /// delay and loss; returns its counters.
    pub fn relay(
        &self,
        listen: SocketAddr,
        upstream: SocketAddr,
        link: &LinkProfile,
    ) -> anyhow::Result<Arc<RelayStats>> {
        let r = Relay::start(&self.ns(Host::Robot), listen, upstream, link)?;
        let stats = r.stats.clone();
        self.relays.lock().unwrap().push(r);
        Ok(stats)
    }

    /// The robot link goes down (the router's end of the veth): nothing crosses it until
    /// [`Split::link_up`].
    pub fn link_down(&self) -> anyhow::Result<()> {
        in_ns(&self.ns(Host::Router), &["ip", "link", "set", "b0", "down"])
    }

    /// The robot link comes back.
    pub fn link_up(&self) -> anyhow::Result<()> {
        in_ns(&self.ns(Host::Router), &["ip", "link", "set", "b0", "up"])
    }

    /// Bytes the robot's link device sent and received so far (TCP/IP headers included).
    pub fn robot_link_bytes(&self) -> anyhow::Result<(u64, u64)> {
        let read = |what: &str| -> anyhow::Result<u64> {
            let out = Command::new("ip")
                .args([
                    "netns",
                    "exec",
                    &self.ns(Host::Robot),
                    "cat",
                    &format!("/sys/class/net/{ROBOT_DEV}/statistics/{what}"),
                ])
                .output()?;
            Ok(String::from_utf8_lossy(&out.stdout).trim().parse()?)
        };
        Ok((read("tx_bytes")?, read("rx_bytes")?))
    }
}

/// The arguments of `vitastar up --profile <profile>` in the secure deploy, with the
/// credentials (and maps) in `state` and the service binaries next to `vitastar`.
pub fn up_args(profile: &str, state: &Path) -> Vec<String> {
    let up = bin_path("vitastar");
    [
        "up",
        "--profile",
        profile,
        "--secure",
        "--state-dir",
        &state.display().to_string(),
        "--bin-dir",
        &up.parent().unwrap_or(Path::new(".")).display().to_string(),
    ]
    .map(String::from)
    .to_vec()
}

impl Split {
    /// Starts the router host (`vitastar up --profile router`, listening on `port` on every
    /// address) and the GPU box (`--profile gpu-box`: map-ingest with the bundled MRPB maps and
    /// astar-search, no guidance), secure, credentials in `state`; returns them once both
    /// printed `vitastar up: ready`.
    pub fn up_router_and_gpu(&self, state: &Path, port: u16) -> anyhow::Result<(Proc, Proc)> {
        let up = bin_path("vitastar");
        let mut a = up_args("router", state);
        a.extend(["-l".into(), format!("tcp/0.0.0.0:{port}")]);
        let router = self.spawn(Host::Router, "up-router", &up, &a, &[])?;
        if !wait_until(Duration::from_secs(30), || {
            router.log().contains("vitastar up: ready")
        }) {
            bail!("router not ready:\n{}", router.log());
        }
        let mut a = up_args("gpu-box", state);
        a.extend([
            "-e".into(),
            format!("tcp/{ROUTER_GPU_ADDR}:{port}"),
            "--no-guidance".into(),
            "--maps-dir".into(),
            maps_dir().display().to_string(),
        ]);
        let gpu = self.spawn(Host::Gpu, "up-gpu", &up, &a, &[])?;
        if !wait_until(Duration::from_secs(90), || {
            gpu.log().contains("vitastar up: ready")
        }) {
            bail!("gpu box not ready:\n{}\n{}", gpu.log(), router.log());
        }
        Ok((router, gpu))
    }
}

impl Drop for Split {
    fn drop(&mut self) {
        for r in self.relays.lock().unwrap_or_else(|e| e.into_inner()).iter() {
            r.stop();
        }
        for host in [Host::Robot, Host::Gpu, Host::Router] {
            kill_all_in(&self.ns(host));
        }
        self.holders.clear();
        for host in [Host::Robot, Host::Gpu, Host::Router] {
            let _ = ip(&["netns", "del", &self.ns(host)]);
        }
        // The host end goes with its peer's namespace; once the last process has exited.
        let dev = self.host_dev.clone();
        wait_until(Duration::from_secs(5), || {
            !Path::new("/sys/class/net").join(&dev).exists()
        });
        let _ = ip(&["link", "del", &dev]);
    }
}

/// Bytes through a [`Relay`] and its connections.
#[derive(Debug, Default)]
pub struct RelayStats {
    /// Robot to router (uplink).
    pub up: AtomicU64,
    /// Router to robot (downlink).
    pub down: AtomicU64,
    /// Connections accepted.
    pub connections: AtomicU64,
    /// Connections refused because the upstream could not be reached.
    pub refused: AtomicU64,
}

impl RelayStats {
    /// Both directions together.
    pub fn total(&self) -> u64 {
        self.up.load(Ordering::Relaxed) + self.down.load(Ordering::Relaxed)
    }
}

/// A TCP relay in a network namespace: each accepted connection is joined to `upstream`; each
/// direction is delayed by half the link's round trip, and a lost segment (probability `loss`
/// per 1448 bytes) stalls the stream by two round trips. Stopped on drop.
pub struct Relay {
    pub stats: Arc<RelayStats>,
    stop: Arc<AtomicBool>,
}

impl Relay {
    pub fn start(
        ns: &str,
        listen: SocketAddr,
        upstream: SocketAddr,
        link: &LinkProfile,
    ) -> anyhow::Result<Relay> {
        let stats = Arc::new(RelayStats::default());
        let stop = Arc::new(AtomicBool::new(false));
        let (tx, rx) = mpsc::channel::<anyhow::Result<()>>();
        let (s2, stop2, link, ns) = (stats.clone(), stop.clone(), *link, ns.to_string());
        std::thread::Builder::new()
            .name("relay".into())
            .spawn(move || {
                let r = enter_netns(&ns).and_then(|_| {
                    TcpListener::bind(listen).with_context(|| format!("relay bind {listen}"))
                });
                let listener = match r {
                    Ok(l) => {
                        let _ = tx.send(Ok(()));
                        l
                    }
                    Err(e) => {
                        let _ = tx.send(Err(e));
                        return;
                    }
                };
                let mut seed = 0x9e37_79b9_7f4a_7c15u64 ^ u64::from(listen.port());
                // Non-blocking accepts, so that a stopped relay ends its thread.
                let _ = listener.set_nonblocking(true);
                while !stop2.load(Ordering::Relaxed) {
                    let down = match listener.accept() {
                        Ok((d, _)) => d,
                        Err(_) => {
                            std::thread::sleep(Duration::from_millis(10));
                            continue;
                        }
                    };
                    let _ = down.set_nonblocking(false);
                    s2.connections.fetch_add(1, Ordering::Relaxed);
                    // Threads inherit this thread's network namespace.
                    match TcpStream::connect_timeout(&upstream, Duration::from_secs(2)) {
                        Ok(up) => {
                            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
                            join(down, up, link, s2.clone(), stop2.clone(), seed);
                        }
                        Err(_) => {
                            s2.refused.fetch_add(1, Ordering::Relaxed);
                            let _ = down.shutdown(Shutdown::Both);
                        }
                    }
                }
            })?;
        rx.recv_timeout(Duration::from_secs(10))
            .context("relay did not start")??;
        Ok(Relay { stats, stop })
    }

    fn stop(&self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

impl Drop for Relay {
    fn drop(&mut self) {
        self.stop();
    }
}

/// Moves the calling thread into network namespace `ns` (`/run/netns/<ns>`).
fn enter_netns(ns: &str) -> anyhow::Result<()> {
    let f = std::fs::File::open(format!("/run/netns/{ns}"))
        .with_context(|| format!("no network namespace {ns}"))?;
    use std::os::fd::AsRawFd;
    // SAFETY: setns(2) on an open namespace file descriptor, for this thread only.
    let r = unsafe { libc::setns(f.as_raw_fd(), libc::CLONE_NEWNET) };
    if r != 0 {
        bail!("setns {ns}: {}", std::io::Error::last_os_error());
    }
    Ok(())
}

/// Joins two streams, each direction through its own delay line.
fn join(
    down: TcpStream,
    up: TcpStream,
    link: LinkProfile,
    stats: Arc<RelayStats>,
    stop: Arc<AtomicBool>,
    seed: u64,
) {
    let _ = down.set_nodelay(true);
    let _ = up.set_nodelay(true);
    let pairs = [
        (down.try_clone(), up.try_clone(), true, seed),
        (up.try_clone(), down.try_clone(), false, seed ^ 0x5555),
    ];
    for (from, to, uplink, seed) in pairs {
        let (Ok(from), Ok(to)) = (from, to) else {
            return;
        };
        let (stats, stop) = (stats.clone(), stop.clone());
        let _ = std::thread::Builder::new()
            .name("relay-dir".into())
            .spawn(move || pipe(from, to, link, uplink, &stats, &stop, seed));
    }
}

/// Copies `from` to `to` with the link's one-way delay and loss stalls; at the end of either
/// side both sockets are shut down.
fn pipe(
    mut from: TcpStream,
    to: TcpStream,
    link: LinkProfile,
    uplink: bool,
    stats: &RelayStats,
    stop: &AtomicBool,
    mut rng: u64,
) {
    let one_way = Duration::from_micros(u64::from(link.rtt_ms) * 500);
    let stall = Duration::from_millis(u64::from(link.rtt_ms) * 2);
    let (tx, rx) = mpsc::channel::<(Instant, Vec<u8>)>();
    let mut writer = to.try_clone().expect("clone relay socket");
    let w = std::thread::spawn(move || {
        for (at, chunk) in rx {
            let now = Instant::now();
            if at > now {
                std::thread::sleep(at - now);
            }
            if writer.write_all(&chunk).is_err() {
                break;
            }
        }
        let _ = writer.shutdown(Shutdown::Both);
    });
    let counter = if uplink { &stats.up } else { &stats.down };
    let mut buf = vec![0u8; 64 * 1024];
    let mut last = Instant::now();
    loop {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        let n = match from.read(&mut buf) {
            Ok(0) | Err(_) => break,
            Ok(n) => n,
        };
        counter.fetch_add(n as u64, Ordering::Relaxed);
        let mut at = (Instant::now() + one_way).max(last);
        if link.loss > 0.0 {
            for _ in 0..n.div_ceil(1448) {
                // xorshift64*: a fixed sequence per connection and direction.
                rng ^= rng >> 12;
                rng ^= rng << 25;
                rng ^= rng >> 27;
                let u =
                    (rng.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64;
                if u < link.loss {
                    at += stall;
                }
            }
        }
        last = at;
        if tx.send((at, buf[..n].to_vec())).is_err() {
            break;
        }
    }
    drop(tx);
    let _ = w.join();
    let _ = from.shutdown(Shutdown::Both);
    let _ = to.shutdown(Shutdown::Both);
}

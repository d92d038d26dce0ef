//! Zenoh sessions with explicit TCP endpoints and no scouting: the world is a peer that listens,
//! every agent a client that connects to it. Nothing is discovered by multicast or gossip, so a
//! run works in sandboxes without multicast and across hosts that only see one TCP port.

use std::net::{SocketAddr, TcpListener, ToSocketAddrs};
use std::time::Duration;
use zenoh::{Config, Session, Wait};

/// The one transport this build carries (zenoh with `transport_tcp` only).
const SCHEME: &str = "tcp/";

/// Checks that `endpoint` is `tcp/HOST:PORT` with a host that resolves and a port; returns the
/// socket address it names (the first one, if the host has several).
///
/// ## Errors
/// A message naming the endpoint and what is wrong with it.
pub fn check_endpoint(endpoint: &str) -> Result<SocketAddr, String> {
    let Some(addr) = endpoint.strip_prefix(SCHEME) else {
        return Err(format!(
            "endpoint `{endpoint}`: expected tcp/HOST:PORT (this build carries TCP only), \
             e.g. tcp/127.0.0.1:7447"
        ));
    };
    // Zenoh's own endpoint options (`#…`, `?…`) are not needed here and would hide typos.
    if addr.contains(['#', '?', '/']) {
        return Err(format!(
            "endpoint `{endpoint}`: expected tcp/HOST:PORT without options"
        ));
    }
    let mut addrs = addr
        .to_socket_addrs()
        .map_err(|e| format!("endpoint `{endpoint}`: {e} (expected tcp/HOST:PORT)"))?;
    addrs
        .next()
        .ok_or_else(|| format!("endpoint `{endpoint}`: the host resolves to no address"))
}

/// A free loopback endpoint, `tcp/127.0.0.1:PORT`: the port the OS gives a listener on port 0,
/// released at once for the world's session to bind (zenoh's stable API does not say which port
/// it bound itself). Another process could take it in between; the world then fails with
/// "port in use" and the run can be started again.
///
/// ## Errors
/// When no loopback port can be bound.
pub fn free_loopback_endpoint() -> Result<String, String> {
    let listener = TcpListener::bind("127.0.0.1:0")
        .map_err(|e| format!("finding a free loopback port: {e}"))?;
    let port = listener
        .local_addr()
        .map_err(|e| format!("finding a free loopback port: {e}"))?
        .port();
    Ok(format!("tcp/127.0.0.1:{port}"))
}

/// Fails with "port in use" before zenoh tries, so that the message is ours and names the
/// endpoint (zenoh's own only says that it could not listen).
fn check_bindable(endpoint: &str, addr: SocketAddr) -> Result<(), String> {
    match TcpListener::bind(addr) {
        Ok(_) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::AddrInUse => Err(format!(
            "--listen {endpoint}: the port is in use (another run or program listens there); \
             choose another with --listen tcp/HOST:PORT or leave --listen out for a free one"
        )),
        Err(e) => Err(format!("--listen {endpoint}: cannot listen there: {e}")),
    }
}

fn json_list(items: &[String]) -> String {
    let quoted: Vec<String> = items.iter().map(|e| format!("\"{e}\"")).collect();
    format!("[{}]", quoted.join(","))
}

fn base_config(mode: &str) -> Result<Config, String> {
    let mut c = Config::default();
    let set = |c: &mut Config, key: &str, value: &str| {
        c.insert_json5(key, value)
            .map_err(|e| format!("zenoh configuration `{key}` = {value}: {e}"))
    };
    set(&mut c, "mode", &format!("\"{mode}\""))?;
    set(&mut c, "scouting/multicast/enabled", "false")?;
    set(&mut c, "scouting/gossip/enabled", "false")?;
    // No timestamps, no admin space: nothing the protocol reads.
    set(&mut c, "timestamping/enabled", "false")?;
    set(&mut c, "adminspace/enabled", "false")?;
    Ok(c)
}

/// The world's session: a peer listening on `listen` (and connecting to `connect`, e.g. a zenoh
/// router, if given).
///
/// ## Errors
/// Bad endpoints, a port in use, or zenoh refusing to open, as a message for the user.
pub fn open_world(listen: &[String], connect: &[String]) -> Result<Session, String> {
    for e in listen {
        let addr = check_endpoint(e)?;
        check_bindable(e, addr)?;
    }
    for e in connect {
        check_endpoint(e)?;
    }
    let mut c = base_config("peer")?;
    let set = |c: &mut Config, key: &str, value: &str| {
        c.insert_json5(key, value)
            .map_err(|e| format!("zenoh configuration `{key}` = {value}: {e}"))
    };
    set(&mut c, "listen/endpoints", &json_list(listen))?;
    set(&mut c, "listen/exit_on_failure", "true")?;
    set(&mut c, "connect/endpoints", &json_list(connect))?;
    set(&mut c, "connect/exit_on_failure", "true")?;
    set(&mut c, "connect/timeout_ms", "10000")?;
    // 64 agents and more: one session each.
    set(&mut c, "transport/unicast/max_sessions", "4096")?;
    zenoh::open(c)
        .wait()
        .map_err(|e| format!("opening the world's zenoh session on {listen:?}: {e}"))
}

/// An agent's session: a client of the world (or of a router) at `connect`, giving up after
/// `timeout`.
///
/// ## Errors
/// Bad endpoints, or nothing answering there within `timeout`.
pub fn open_agent(connect: &[String], timeout: Duration) -> Result<Session, String> {
    if connect.is_empty() {
        return Err("--connect tcp/HOST:PORT: the world's endpoint is needed".to_owned());
    }
    for e in connect {
        check_endpoint(e)?;
    }
    let mut c = base_config("client")?;
    let set = |c: &mut Config, key: &str, value: &str| {
        c.insert_json5(key, value)
            .map_err(|e| format!("zenoh configuration `{key}` = {value}: {e}"))
    };
    set(&mut c, "connect/endpoints", &json_list(connect))?;
    set(&mut c, "connect/exit_on_failure", "true")?;
    set(
        &mut c,
        "connect/timeout_ms",
        &timeout.as_millis().to_string(),
    )?;
    zenoh::open(c).wait().map_err(|e| {
        format!(
            "cannot reach the world at {}: {e} (is `mwmr-sim run … --transport zenoh` listening \
             there?)",
            connect.join(", ")
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoints_must_be_tcp_host_port() {
        assert!(check_endpoint("tcp/127.0.0.1:7447").is_ok());
        assert!(check_endpoint("tcp/localhost:7447").is_ok());
        for bad in [
            "udp/127.0.0.1:7447",
            "127.0.0.1:7447",
            "tcp/127.0.0.1",
            "tcp/127.0.0.1:99999",
            "tcp/127.0.0.1:7447#iface=lo",
        ] {
            let e = check_endpoint(bad).expect_err(bad);
            assert!(e.contains(bad), "{e}");
        }
    }

    #[test]
    fn a_port_in_use_is_named() {
        let held = TcpListener::bind("127.0.0.1:0").expect("bind");
        let port = held.local_addr().expect("addr").port();
        let e = format!("tcp/127.0.0.1:{port}");
        let err = open_world(std::slice::from_ref(&e), &[]).expect_err("in use");
        assert!(err.contains("in use") && err.contains(&e), "{err}");
    }
}

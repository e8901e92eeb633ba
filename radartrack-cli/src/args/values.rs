//! Value parsers shared by every subcommand, so that one kind of value is refused with one message.

use std::net::{SocketAddr, ToSocketAddrs as _};

/// A count of frames: a whole number ≥ 1. Negative-looking values reach this parser (the flags that
/// use it allow them), so `--frames -5` is refused as a count, not as an unknown argument.
///
/// # Errors
///
/// A message for 0, a negative number or anything that is not a whole number.
pub(crate) fn frame_count(s: &str) -> Result<u64, String> {
    match s.trim().parse::<i128>() {
        Ok(n) if n >= 1 => u64::try_from(n).map_err(|_| format!("{s} is too large")),
        Ok(_) => Err(format!("must be ≥ 1, got {s}")),
        Err(_) => Err(format!("must be a whole number ≥ 1, got '{s}'")),
    }
}

/// A listening or destination address given as `HOST:PORT`, where HOST is an IP address or a name
/// (`localhost:8080`); a name is resolved now, to its first address.
///
/// # Errors
///
/// A message for a missing port or a name that does not resolve.
pub(crate) fn host_port(s: &str) -> Result<SocketAddr, String> {
    if let Ok(addr) = s.parse::<SocketAddr>() {
        return Ok(addr);
    }
    let expected = "expected HOST:PORT, e.g. 127.0.0.1:8080, localhost:8080 or [::1]:8080";
    if s.rsplit_once(':').is_none_or(|(host, port)| host.is_empty() || port.parse::<u16>().is_err())
    {
        return Err(format!("'{s}': {expected}"));
    }
    let mut addrs = s.to_socket_addrs().map_err(|e| format!("'{s}' does not resolve: {e}"))?;
    addrs.next().ok_or_else(|| format!("'{s}' resolves to no address"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_frame_count_is_a_whole_number_of_at_least_one() {
        assert_eq!(frame_count("1"), Ok(1));
        assert_eq!(frame_count("40"), Ok(40));
        assert_eq!(frame_count("0"), Err("must be ≥ 1, got 0".into()));
        assert_eq!(frame_count("-5"), Err("must be ≥ 1, got -5".into()));
        assert!(frame_count("2.5").unwrap_err().contains("whole number"));
    }

    #[test]
    fn host_names_and_ip_addresses_are_accepted_with_a_port() {
        assert_eq!(host_port("127.0.0.1:8080"), Ok(SocketAddr::from(([127, 0, 0, 1], 8080))));
        let local = host_port("localhost:8081").unwrap();
        assert!(local.ip().is_loopback() && local.port() == 8081, "{local}");
        assert!(host_port("localhost").unwrap_err().contains("HOST:PORT"));
        assert!(host_port(":80").unwrap_err().contains("HOST:PORT"));
    }
}

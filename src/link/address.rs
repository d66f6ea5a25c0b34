//! Link addresses as the MAVLink tools spell them (`udpin:HOST:PORT`, `udpout:HOST:PORT`,
//! `tcpin:HOST:PORT`, `tcpout:HOST:PORT`, `serial:PATH:BAUD`), parsed into a typed enum.

use std::fmt;
use std::net::{SocketAddr, ToSocketAddrs};
use std::str::FromStr;

/// Where a link listens or connects.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Address {
    /// Bind this UDP address and answer every peer that sends to it.
    UdpIn(SocketAddr),
    /// Send to this one UDP peer (from an ephemeral local port).
    UdpOut(SocketAddr),
    /// Listen for TCP connections here.
    TcpIn(SocketAddr),
    /// Connect to this TCP server.
    TcpOut(SocketAddr),
    /// A serial device at a baud rate.
    Serial { path: String, baud: u32 },
}

/// Why an address string was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum AddressError {
    #[error(
        "link address `{0}` has no known scheme: expected udpin:, udpout:, tcpin:, tcpout: or serial:"
    )]
    Scheme(String),
    #[error("link address `{0}`: expected HOST:PORT after the scheme")]
    HostPort(String),
    #[error("link address `{addr}`: port `{port}` is not a number in 0..=65535")]
    Port { addr: String, port: String },
    #[error("link address `{addr}`: host `{host}` does not resolve to an IP address")]
    Host { addr: String, host: String },
    #[error("link address `{0}`: expected serial:PATH:BAUD")]
    Serial(String),
    #[error("link address `{addr}`: baud rate `{baud}` is not a positive whole number")]
    Baud { addr: String, baud: String },
}

fn host_port(addr: &str, rest: &str) -> Result<SocketAddr, AddressError> {
    let (host, port) = rest
        .rsplit_once(':')
        .ok_or_else(|| AddressError::HostPort(addr.to_string()))?;
    if host.is_empty() {
        return Err(AddressError::HostPort(addr.to_string()));
    }
    let port_num: u16 = port.parse().map_err(|_| AddressError::Port {
        addr: addr.to_string(),
        port: port.to_string(),
    })?;
    let host_clean = host.trim_start_matches('[').trim_end_matches(']');
    if let Ok(ip) = host_clean.parse::<std::net::IpAddr>() {
        return Ok(SocketAddr::new(ip, port_num));
    }
    (host_clean, port_num)
        .to_socket_addrs()
        .ok()
        .and_then(|mut it| it.next())
        .ok_or_else(|| AddressError::Host {
            addr: addr.to_string(),
            host: host.to_string(),
        })
}

impl FromStr for Address {
    type Err = AddressError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (scheme, rest) = s
            .split_once(':')
            .ok_or_else(|| AddressError::Scheme(s.to_string()))?;
        match scheme {
            "udpin" => Ok(Address::UdpIn(host_port(s, rest)?)),
            "udpout" => Ok(Address::UdpOut(host_port(s, rest)?)),
            "tcpin" => Ok(Address::TcpIn(host_port(s, rest)?)),
            "tcpout" => Ok(Address::TcpOut(host_port(s, rest)?)),
            "serial" => {
                let (path, baud) = rest
                    .rsplit_once(':')
                    .ok_or_else(|| AddressError::Serial(s.to_string()))?;
                if path.is_empty() {
                    return Err(AddressError::Serial(s.to_string()));
                }
                let baud_num: u32 =
                    baud.parse()
                        .ok()
                        .filter(|b| *b > 0)
                        .ok_or_else(|| AddressError::Baud {
                            addr: s.to_string(),
                            baud: baud.to_string(),
                        })?;
                Ok(Address::Serial {
                    path: path.to_string(),
                    baud: baud_num,
                })
            }
            _ => Err(AddressError::Scheme(s.to_string())),
        }
    }
}

impl fmt::Display for Address {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Address::UdpIn(a) => write!(f, "udpin:{a}"),
            Address::UdpOut(a) => write!(f, "udpout:{a}"),
            Address::TcpIn(a) => write!(f, "tcpin:{a}"),
            Address::TcpOut(a) => write!(f, "tcpout:{a}"),
            Address::Serial { path, baud } => write!(f, "serial:{path}:{baud}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_every_scheme() {
        assert_eq!(
            "udpin:127.0.0.1:14550".parse::<Address>().unwrap(),
            Address::UdpIn("127.0.0.1:14550".parse().unwrap())
        );
        assert_eq!(
            "udpout:127.0.0.1:0".parse::<Address>().unwrap(),
            Address::UdpOut("127.0.0.1:0".parse().unwrap())
        );
        assert_eq!(
            "tcpin:0.0.0.0:5760".parse::<Address>().unwrap(),
            Address::TcpIn("0.0.0.0:5760".parse().unwrap())
        );
        assert_eq!(
            "tcpout:[::1]:5760".parse::<Address>().unwrap(),
            Address::TcpOut("[::1]:5760".parse().unwrap())
        );
        assert_eq!(
            "serial:/dev/ttyAMA0:921600".parse::<Address>().unwrap(),
            Address::Serial {
                path: "/dev/ttyAMA0".into(),
                baud: 921600
            }
        );
    }

    #[test]
    fn display_round_trips() {
        for s in [
            "udpin:127.0.0.1:14550",
            "udpout:127.0.0.1:9",
            "serial:/dev/ttyUSB0:57600",
        ] {
            assert_eq!(s.parse::<Address>().unwrap().to_string(), s);
        }
    }

    #[test]
    fn errors_name_the_problem() {
        assert!(matches!(
            "udp:1.2.3.4:5".parse::<Address>(),
            Err(AddressError::Scheme(_))
        ));
        assert!(matches!(
            "udpin:127.0.0.1".parse::<Address>(),
            Err(AddressError::HostPort(_))
        ));
        assert!(matches!(
            "udpin:127.0.0.1:99999".parse::<Address>(),
            Err(AddressError::Port { .. })
        ));
        assert!(matches!(
            "udpin::14550".parse::<Address>(),
            Err(AddressError::HostPort(_))
        ));
        assert!(matches!(
            "serial:/dev/ttyS0:fast".parse::<Address>(),
            Err(AddressError::Baud { .. })
        ));
        assert!(matches!(
            "serial:/dev/ttyS0:0".parse::<Address>(),
            Err(AddressError::Baud { .. })
        ));
        let msg = "udpin:127.0.0.1:x"
            .parse::<Address>()
            .unwrap_err()
            .to_string();
        assert!(msg.contains("port `x`"), "{msg}");
    }
}

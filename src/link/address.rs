//! Link addresses in the pymavlink / MAVProxy syntax.

use std::fmt;
use std::str::FromStr;

use thiserror::Error;

/// Where the daemon (or the simulated vehicle) talks MAVLink.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Address {
    /// `udpin:HOST:PORT`: bind there and answer whoever sent datagrams recently (the last
    /// sender, and any other heard in the last seconds).
    UdpIn {
        /// Host name or IP address to bind.
        host: String,
        /// Port to bind (0 picks a free one, reported in the `started` event).
        port: u16,
    },
    /// `udpout:HOST:PORT`: send there from an ephemeral local port.
    UdpOut {
        /// Destination host.
        host: String,
        /// Destination port.
        port: u16,
    },
    /// `tcpout:HOST:PORT`: connect there, reconnecting with backoff when the connection drops.
    TcpOut {
        /// Server host.
        host: String,
        /// Server port.
        port: u16,
    },
    /// `serial:DEVICE:BAUD`: a serial port (telemetry radio, flight controller UART or USB).
    Serial {
        /// Device path, e.g. `/dev/ttyACM0`.
        device: String,
        /// Baud rate.
        baud: u32,
    },
}

/// Why an address string was refused.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum AddressError {
    /// No `scheme:` prefix, or one we do not speak.
    #[error(
        "unknown link scheme in {0:?}: expected udpin:HOST:PORT, udpout:HOST:PORT, tcpout:HOST:PORT or serial:DEVICE:BAUD"
    )]
    UnknownScheme(String),
    /// The part after the scheme is not `HOST:PORT` / `DEVICE:BAUD`.
    #[error("malformed address {address:?}: {problem}")]
    Malformed {
        /// The whole address as given.
        address: String,
        /// What is wrong with it.
        problem: &'static str,
    },
}

impl Address {
    /// The default of `rotorfdi run`: where a ground station listens, on loopback only.
    pub fn default_daemon() -> Address {
        Address::UdpIn {
            host: "127.0.0.1".to_string(),
            port: 14550,
        }
    }

    /// Whether this binds every interface (`0.0.0.0`, `::`), which deserves a warning: anyone
    /// on the network can then feed the detector.
    pub fn binds_all_interfaces(&self) -> bool {
        match self {
            Address::UdpIn { host, .. } => {
                matches!(host.as_str(), "0.0.0.0" | "::" | "[::]" | "0:0:0:0:0:0:0:0")
            }
            _ => false,
        }
    }

    /// Whether the transport delivers datagrams (each one a whole set of frames) rather than a
    /// byte stream whose frames may be split across reads.
    pub fn is_datagram(&self) -> bool {
        matches!(self, Address::UdpIn { .. } | Address::UdpOut { .. })
    }
}

/// Splits `HOST:PORT`, allowing a bracketed IPv6 host (`[::1]:14550`).
fn host_and_number<'a>(address: &str, rest: &'a str) -> Result<(String, &'a str), AddressError> {
    let malformed = |problem| AddressError::Malformed {
        address: address.to_string(),
        problem,
    };
    let (host, number) = rest
        .rsplit_once(':')
        .ok_or_else(|| malformed("expected HOST:PORT"))?;
    let host = host
        .strip_prefix('[')
        .and_then(|h| h.strip_suffix(']'))
        .unwrap_or(host);
    if host.is_empty() {
        return Err(malformed("empty host"));
    }
    Ok((host.to_string(), number))
}

fn port_of(address: &str, text: &str) -> Result<u16, AddressError> {
    text.parse().map_err(|_| AddressError::Malformed {
        address: address.to_string(),
        problem: "port must be a number in 0..=65535",
    })
}

impl FromStr for Address {
    type Err = AddressError;

    fn from_str(text: &str) -> Result<Address, AddressError> {
        let (scheme, rest) = text
            .split_once(':')
            .ok_or_else(|| AddressError::UnknownScheme(text.to_string()))?;
        match scheme {
            "udpin" | "udpout" | "tcpout" | "tcp" => {
                let (host, number) = host_and_number(text, rest)?;
                let port = port_of(text, number)?;
                let outgoing_port_zero = port == 0 && scheme != "udpin";
                if outgoing_port_zero {
                    return Err(AddressError::Malformed {
                        address: text.to_string(),
                        problem: "cannot send to port 0",
                    });
                }
                Ok(match scheme {
                    "udpin" => Address::UdpIn { host, port },
                    "udpout" => Address::UdpOut { host, port },
                    _ => Address::TcpOut { host, port },
                })
            }
            "serial" => {
                let (device, number) =
                    rest.rsplit_once(':')
                        .ok_or_else(|| AddressError::Malformed {
                            address: text.to_string(),
                            problem: "expected serial:DEVICE:BAUD",
                        })?;
                if device.is_empty() {
                    return Err(AddressError::Malformed {
                        address: text.to_string(),
                        problem: "empty device",
                    });
                }
                let baud =
                    number
                        .parse()
                        .ok()
                        .filter(|b| *b > 0)
                        .ok_or(AddressError::Malformed {
                            address: text.to_string(),
                            problem: "baud must be a positive number",
                        })?;
                Ok(Address::Serial {
                    device: device.to_string(),
                    baud,
                })
            }
            _ => Err(AddressError::UnknownScheme(text.to_string())),
        }
    }
}

/// Writes a host, bracketing IPv6 literals so the result parses back.
fn write_host(f: &mut fmt::Formatter<'_>, host: &str) -> fmt::Result {
    if host.contains(':') {
        write!(f, "[{host}]")
    } else {
        f.write_str(host)
    }
}

impl fmt::Display for Address {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (scheme, host, port) = match self {
            Address::UdpIn { host, port } => ("udpin", host, port),
            Address::UdpOut { host, port } => ("udpout", host, port),
            Address::TcpOut { host, port } => ("tcpout", host, port),
            Address::Serial { device, baud } => return write!(f, "serial:{device}:{baud}"),
        };
        write!(f, "{scheme}:")?;
        write_host(f, host)?;
        write!(f, ":{port}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_scheme_parses_and_prints_back() {
        for text in [
            "udpin:127.0.0.1:14550",
            "udpout:localhost:14540",
            "tcpout:127.0.0.1:5760",
            "serial:/dev/ttyACM0:921600",
            "udpin:[::1]:14550",
            "udpin:0.0.0.0:0",
        ] {
            let address: Address = text.parse().unwrap();
            assert_eq!(address.to_string(), text);
        }
        assert_eq!(
            "tcp:10.0.0.1:5760".parse::<Address>().unwrap(),
            Address::TcpOut {
                host: "10.0.0.1".into(),
                port: 5760
            }
        );
    }

    #[test]
    fn bad_addresses_are_refused_with_a_reason() {
        for text in [
            "",
            "14550",
            "udp:127.0.0.1:14550",
            "udpin:127.0.0.1",
            "udpin::14550",
            "udpin:127.0.0.1:99999",
            "udpout:127.0.0.1:0",
            "serial:/dev/ttyUSB0",
            "serial:/dev/ttyUSB0:fast",
            "serial::57600",
            "serial:/dev/ttyUSB0:0",
        ] {
            assert!(text.parse::<Address>().is_err(), "{text:?} was accepted");
        }
    }

    #[test]
    fn wildcard_binds_are_recognised() {
        assert!(
            "udpin:0.0.0.0:14550"
                .parse::<Address>()
                .unwrap()
                .binds_all_interfaces()
        );
        assert!(
            "udpin:[::]:14550"
                .parse::<Address>()
                .unwrap()
                .binds_all_interfaces()
        );
        assert!(!Address::default_daemon().binds_all_interfaces());
        assert!(Address::default_daemon().is_datagram());
    }
}

//! Who may ask: a request is answered only when its Host header names the
//! address the server listens on (by its IP, or as `localhost` for a
//! loopback address) and its Origin, when sent, is that address over
//! http. A page of another site that rebinds its name to 127.0.0.1 sends
//! its own name as Host and is refused; so is a cross-site fetch.

use std::net::SocketAddr;

/// The Host values the server answers to, e.g. `127.0.0.1:8123` and
/// `localhost:8123`.
#[derive(Clone, Debug)]
pub(super) struct Hosts(Vec<String>);

impl Hosts {
    /// The names of `addr`.
    pub(super) fn of(addr: SocketAddr) -> Hosts {
        let port = addr.port();
        let mut names = vec![match addr {
            SocketAddr::V4(a) => format!("{}:{port}", a.ip()),
            SocketAddr::V6(a) => format!("[{}]:{port}", a.ip()),
        }];
        if addr.ip().is_loopback() {
            names.push(format!("localhost:{port}"));
        }
        Hosts(names)
    }

    /// Why a request with these headers is refused, or None.
    pub(super) fn refusal(&self, host: Option<&str>, origin: Option<&str>) -> Option<String> {
        let Some(host) = host else {
            return Some("no Host header".into());
        };
        if !self.0.iter().any(|h| h.eq_ignore_ascii_case(host)) {
            return Some(format!(
                "Host {host:?} is not this server ({}): refused (DNS rebinding)",
                self.0.join(" or ")
            ));
        }
        match origin {
            Some(o)
                if !self
                    .0
                    .iter()
                    .any(|h| o.eq_ignore_ascii_case(&format!("http://{h}"))) =>
            {
                Some(format!("Origin {o:?} is another site: refused"))
            }
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_this_servers_names_are_answered() {
        let h = Hosts::of("127.0.0.1:8123".parse().unwrap());
        assert_eq!(h.refusal(Some("127.0.0.1:8123"), None), None);
        assert_eq!(
            h.refusal(Some("LOCALHOST:8123"), Some("http://localhost:8123")),
            None
        );
        for bad in [
            "evil.example:8123",
            "127.0.0.1:8124",
            "localhost",
            "127.0.0.1",
        ] {
            assert!(h.refusal(Some(bad), None).is_some(), "{bad}");
        }
        assert!(h.refusal(None, None).is_some());
        let cross = h.refusal(Some("127.0.0.1:8123"), Some("http://evil.example"));
        assert!(cross.unwrap().contains("another site"));
        assert!(h
            .refusal(Some("127.0.0.1:8123"), Some("https://127.0.0.1:8123"))
            .is_some());
        // another interface has no `localhost`
        let lan = Hosts::of("192.168.1.5:80".parse().unwrap());
        assert!(lan.refusal(Some("localhost:80"), None).is_some());
        assert_eq!(lan.refusal(Some("192.168.1.5:80"), None), None);
    }
}

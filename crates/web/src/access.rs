//! Who may ask what (docs/live-view.md): where the server listens and the token.
//!
//! - `--web` alone (and no `[web] listen`) listens on loopback, `127.0.0.1:8080`;
//! - listening anywhere else needs a token: `[web] token`, or one generated at start (from
//!   the kernel's random source) and logged once;
//! - with a token, every request but the page itself (`GET /`) and `POST /api/stop` must
//!   carry it, as `Authorization: Bearer TOKEN` or `?token=TOKEN`; otherwise 401. Stopping is
//!   always safe, so STOP asks for no more than reaching the page.

use std::io::Read;
use std::net::{Ipv4Addr, SocketAddr};

use follower_runtime::config::{StreamResolution, WebConfig};

use crate::WebError;

/// Where `--web` alone listens: loopback, port 8080.
pub const DEFAULT_LISTEN: SocketAddr =
    SocketAddr::new(std::net::IpAddr::V4(Ipv4Addr::LOCALHOST), 8080);

/// The server's settings, resolved from `[web]` and `--web`.
#[derive(Clone, Debug, PartialEq)]
pub struct WebOptions {
    /// Where to listen.
    pub listen: SocketAddr,
    /// The token requests must carry, if any.
    pub token: Option<String>,
    /// True when the token was generated at start (not set in `[web] token`).
    pub token_generated: bool,
    /// Frames per second of the camera stream.
    pub stream_fps: f64,
    /// The camera stream's resolution.
    pub resolution: StreamResolution,
}

impl WebOptions {
    /// The server asked for by `--web` (`cli`: `None` when not given, `Some(None)` when given
    /// without an address) and `[web]`; `None` when neither asks for one. `--web ADDR` wins
    /// over `[web] listen`, which wins over loopback. A non-loopback address without a token
    /// gets a generated one.
    pub fn resolve(
        cli: Option<Option<SocketAddr>>,
        config: &WebConfig,
    ) -> Result<Option<Self>, WebError> {
        let listen = match (cli, config.listen) {
            (Some(Some(addr)), _) => addr,
            (Some(None), Some(addr)) | (None, Some(addr)) => addr,
            (Some(None), None) => DEFAULT_LISTEN,
            (None, None) => return Ok(None),
        };
        let (token, token_generated) = match &config.token {
            Some(t) => (Some(t.clone()), false),
            None if listen.ip().is_loopback() => (None, false),
            None => (Some(generate_token()?), true),
        };
        Ok(Some(Self {
            listen,
            token,
            token_generated,
            stream_fps: config.stream_fps,
            resolution: config.stream_resolution,
        }))
    }
}

/// A token of 128 random bits from `/dev/urandom`, as 32 hex digits.
pub fn generate_token() -> Result<String, WebError> {
    let mut bytes = [0u8; 16];
    std::fs::File::open("/dev/urandom")
        .and_then(|mut f| f.read_exact(&mut bytes))
        .map_err(|source| WebError::Io {
            what: "reading /dev/urandom for the live view's token",
            source,
        })?;
    Ok(bytes.iter().map(|b| format!("{b:02x}")).collect())
}

/// True when `a` equals `b`, in a time that depends on their lengths only.
fn same(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

/// True when a request with `authorization` (the header's value) and `query` (the URI's
/// query string) carries `token`, or when there is no token to carry.
pub fn authorized(token: Option<&str>, authorization: Option<&[u8]>, query: Option<&str>) -> bool {
    let Some(token) = token else {
        return true;
    };
    let bearer = authorization
        .and_then(|v| v.strip_prefix(b"Bearer "))
        .is_some_and(|given| same(given, token.as_bytes()));
    // Tokens hold only URL-safe characters, so the query's value is compared as it is.
    let queried = query.is_some_and(|q| {
        q.split('&')
            .filter_map(|pair| pair.strip_prefix("token="))
            .any(|given| same(given.as_bytes(), token.as_bytes()))
    });
    bearer || queried
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(listen: Option<&str>, token: Option<&str>) -> WebConfig {
        WebConfig {
            listen: listen.map(|l| l.parse().unwrap()),
            token: token.map(str::to_owned),
            ..WebConfig::default()
        }
    }

    #[test]
    fn off_unless_asked_loopback_by_default_and_a_token_off_loopback() {
        assert_eq!(
            WebOptions::resolve(None, &config(None, None)).unwrap(),
            None
        );
        let o = WebOptions::resolve(Some(None), &config(None, None))
            .unwrap()
            .unwrap();
        assert_eq!((o.listen, o.token), (DEFAULT_LISTEN, None));
        // [web] listen alone starts it; --web ADDR wins over it.
        let o = WebOptions::resolve(None, &config(Some("127.0.0.1:9000"), None))
            .unwrap()
            .unwrap();
        assert_eq!(o.listen.port(), 9000);
        let o = WebOptions::resolve(
            Some(Some("127.0.0.1:9001".parse().unwrap())),
            &config(Some("127.0.0.1:9000"), None),
        )
        .unwrap()
        .unwrap();
        assert_eq!(o.listen.port(), 9001);
        // Elsewhere: a generated token, 32 hex digits, different each time.
        let o = WebOptions::resolve(
            Some(Some("0.0.0.0:8080".parse().unwrap())),
            &config(None, None),
        )
        .unwrap()
        .unwrap();
        let t = o.token.unwrap();
        assert!(o.token_generated);
        assert!(
            t.len() == 32 && t.chars().all(|c| c.is_ascii_hexdigit()),
            "{t}"
        );
        assert_ne!(t, generate_token().unwrap());
        // A configured token is used, on loopback too.
        let o = WebOptions::resolve(Some(None), &config(None, Some("abcdefgh12")))
            .unwrap()
            .unwrap();
        assert_eq!(o.token.as_deref(), Some("abcdefgh12"));
        assert!(!o.token_generated);
    }

    #[test]
    fn the_token_as_a_bearer_header_or_in_the_query() {
        let t = Some("abcdefgh12");
        assert!(authorized(None, None, None));
        assert!(authorized(t, Some(b"Bearer abcdefgh12"), None));
        assert!(authorized(t, None, Some("x=1&token=abcdefgh12")));
        assert!(!authorized(t, None, None));
        assert!(!authorized(t, Some(b"Bearer abcdefgh1"), None));
        assert!(!authorized(t, Some(b"abcdefgh12"), None));
        assert!(!authorized(t, Some(b"Basic abcdefgh12"), None));
        assert!(!authorized(t, None, Some("token=abcdefgh123")));
        assert!(!authorized(t, None, Some("xtoken=abcdefgh12")));
    }
}

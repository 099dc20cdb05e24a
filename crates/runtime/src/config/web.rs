//! `[web]`: the live view's server (docs/live-view.md): where it listens, its token, and the
//! camera stream's rate and resolution. The server is off unless `listen` is set here or
//! `--web` is given.

use std::net::SocketAddr;

use super::reader::Section;

/// Default frames per second of `/stream.mjpg`.
pub const DEFAULT_STREAM_FPS: f64 = 10.0;

/// Shortest token accepted (characters).
pub const MIN_TOKEN_LEN: usize = 8;

/// Longest token accepted (characters).
pub const MAX_TOKEN_LEN: usize = 128;

/// The stream's resolution.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum StreamResolution {
    /// The camera's own size.
    #[default]
    Full,
    /// Half the width and half the height (a quarter of the pixels to encode).
    Half,
}

impl StreamResolution {
    /// The name in the file: `full` or `half`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Full => "full",
            Self::Half => "half",
        }
    }
}

impl std::str::FromStr for StreamResolution {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "full" => Ok(Self::Full),
            "half" => Ok(Self::Half),
            other => Err(format!("must be \"full\" or \"half\", got \"{other}\"")),
        }
    }
}

/// The live view's settings (`[web]`).
#[derive(Clone, Debug, PartialEq)]
pub struct WebConfig {
    /// Where to listen (`listen = "ADDR:PORT"`); `None`: off unless `--web` is given.
    pub listen: Option<SocketAddr>,
    /// The token requests must carry (`token`); `None`: none on loopback, a generated one
    /// elsewhere.
    pub token: Option<String>,
    /// Frames per second of the camera stream (`stream_fps`).
    pub stream_fps: f64,
    /// The camera stream's resolution (`stream_resolution`).
    pub stream_resolution: StreamResolution,
}

impl Default for WebConfig {
    fn default() -> Self {
        Self {
            listen: None,
            token: None,
            stream_fps: DEFAULT_STREAM_FPS,
            stream_resolution: StreamResolution::default(),
        }
    }
}

/// Why `token` is refused, if it is: it must be [`MIN_TOKEN_LEN`]..=[`MAX_TOKEN_LEN`]
/// characters of `A-Z a-z 0-9 . _ ~ -` (safe in a header and in a URL as they are).
pub fn token_problem(token: &str) -> Option<String> {
    let n = token.chars().count();
    if !(MIN_TOKEN_LEN..=MAX_TOKEN_LEN).contains(&n) {
        return Some(format!(
            "must be {MIN_TOKEN_LEN} to {MAX_TOKEN_LEN} characters long, got {n}"
        ));
    }
    if let Some(c) = token
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || "._~-".contains(*c)))
    {
        return Some(format!(
            "may hold only letters, digits and . _ ~ -, got {c:?}"
        ));
    }
    None
}

/// Reads `[web]`.
pub(super) fn read(s: &mut Section<'_>) -> WebConfig {
    let mut c = WebConfig {
        listen: s.named("listen"),
        ..WebConfig::default()
    };
    if let Some(token) = s.value::<String>("token") {
        match token_problem(&token) {
            Some(problem) => s.issue("token", problem),
            None => c.token = Some(token),
        }
    }
    if let Some(fps) = s.checked(
        "stream_fps",
        |f: f64| (0.5..=60.0).contains(&f),
        |f| format!("must be a number of frames per second in 0.5..=60, got {f}"),
    ) {
        c.stream_fps = fps;
    }
    if let Some(r) = s.named("stream_resolution") {
        c.stream_resolution = r;
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::tests::texts;
    use crate::config::Config;

    #[test]
    fn keys_defaults_and_problems() {
        assert_eq!(Config::parse("", "t").unwrap().web, WebConfig::default());
        let c = Config::parse(
            "[web]\nlisten = \"0.0.0.0:8080\"\ntoken = \"s3cret-token\"\nstream_fps = 5\n\
             stream_resolution = \"half\"\n",
            "t",
        )
        .unwrap()
        .web;
        assert_eq!(c.listen, Some("0.0.0.0:8080".parse().unwrap()));
        assert_eq!(c.token.as_deref(), Some("s3cret-token"));
        assert_eq!(c.stream_fps, 5.0);
        assert_eq!(c.stream_resolution, StreamResolution::Half);
        assert_eq!(
            texts(
                "[web]\nlisten = \"pi:80\"\ntoken = \"short\"\nstream_fps = 0\n\
                 stream_resolution = \"tiny\"\nport = 1\n"
            ),
            [
                "web.port: unknown key (expected one of: listen, token, stream_fps, \
                 stream_resolution)",
                "web.listen: invalid socket address syntax",
                "web.token: must be 8 to 128 characters long, got 5",
                "web.stream_fps: must be a number of frames per second in 0.5..=60, got 0",
                "web.stream_resolution: must be \"full\" or \"half\", got \"tiny\"",
            ]
        );
        assert_eq!(
            texts("[web]\ntoken = \"with space\"\n"),
            ["web.token: may hold only letters, digits and . _ ~ -, got ' '"]
        );
    }
}

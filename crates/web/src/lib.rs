//! # follower-web
//!
//! The live view of `follower run --web` and `follower sim --web` (docs/live-view.md): an
//! HTTP server that shows what the robot sees and why it moves, and stops it.
//!
//! | request | answer |
//! |---|---|
//! | `GET /` | the page (one self-contained HTML file built into the binary; no CDN) |
//! | `GET /stream.mjpg` | the camera, `multipart/x-mixed-replace` JPEG, each part with its frame number and overlay |
//! | `GET /api/state` | the latest [`Telemetry`] as one JSON object |
//! | `GET /api/events` | the same object at the control rate, as server-sent events |
//! | `POST /api/stop` | the operator's STOP: the motors stop through the guard and stay stopped |
//! | `POST /api/resume` | RESUME: the control loop's commands go through again |
//!
//! With a token ([`access`]), every request but `GET /` and `POST /api/stop` carries it, or
//! gets 401. No request changes the configuration or drives the motors beyond stop and
//! resume.
//!
//! The server runs on its own thread (`web`) with its own current-thread tokio runtime, and
//! the JPEG encoder on that runtime's blocking pool: nothing here runs on the control loop's
//! thread, and the loop never waits for it (it only replaces `watch` values in
//! [`follower_runtime::live::Live`]). One module per job: [`access`] (where it listens, the
//! token), [`stream`] (encoding and the multipart body), [`mjpeg`] (a camera's own JPEG
//! frames forwarded as they came), this module (the routes and the
//! server's thread).

#![warn(missing_docs)]

pub mod access;
pub mod mjpeg;
pub mod stream;

use std::net::SocketAddr;
use std::sync::Arc;
use std::thread::JoinHandle;

use axum::body::Body;
use axum::extract::{Request, State};
use axum::http::{header, HeaderValue, StatusCode};
use axum::middleware::{self, Next};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{Html, IntoResponse, Response};
use axum::routing::{get, post};
use axum::serve::ListenerExt;
use axum::Router;
use follower_runtime::live::{Live, Telemetry};
use tokio::sync::{watch, Notify};

pub use access::WebOptions;
use stream::Part;

/// The page, built into the binary.
pub const PAGE: &str = include_str!("page.html");

/// What can go wrong starting or running the live view.
#[derive(Debug, thiserror::Error)]
pub enum WebError {
    /// An operating-system call failed.
    #[error("{what}: {source}")]
    Io {
        /// What was being done.
        what: &'static str,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// The address could not be listened on.
    #[error("live view: cannot listen on {addr}: {source}")]
    Listen {
        /// The address asked for.
        addr: SocketAddr,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// A frame's buffer does not match its size.
    #[error("a {width}x{height} frame whose buffer does not match its size")]
    FrameSize {
        /// The frame's width.
        width: usize,
        /// The frame's height.
        height: usize,
    },
    /// A camera's own JPEG frame whose header could not be walked (so it is not forwarded).
    #[error("a camera JPEG frame cannot be forwarded: {problem}")]
    CameraJpeg {
        /// What is wrong with it.
        problem: &'static str,
    },
    /// The JPEG encoder or the overlay's serialisation failed.
    #[error("encoding a frame: {0}")]
    Encode(String),
}

/// What the handlers share.
#[derive(Clone)]
struct App {
    live: Arc<Live>,
    token: Option<Arc<str>>,
    parts: watch::Sender<Option<Arc<Part>>>,
}

/// A running live view; dropping it (or [`WebServer::shutdown`]) stops the server.
pub struct WebServer {
    addr: SocketAddr,
    token: Option<String>,
    shutdown: Arc<Notify>,
    thread: Option<JoinHandle<()>>,
}

impl std::fmt::Debug for WebServer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WebServer")
            .field("addr", &self.addr)
            .finish_non_exhaustive()
    }
}

impl WebServer {
    /// Listens on `options.listen` (port 0: any free port; [`WebServer::addr`] says which)
    /// and serves `live` from a thread of its own. Logs the page's address once, with the
    /// token when it was generated (the only place a generated token is written).
    pub fn start(options: &WebOptions, live: Arc<Live>) -> Result<Self, WebError> {
        let listener =
            std::net::TcpListener::bind(options.listen).map_err(|source| WebError::Listen {
                addr: options.listen,
                source,
            })?;
        let addr = listener.local_addr().map_err(|source| WebError::Io {
            what: "live view: reading the listening address",
            source,
        })?;
        listener
            .set_nonblocking(true)
            .map_err(|source| WebError::Io {
                what: "live view: setting up the listening socket",
                source,
            })?;
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .thread_name("web-encode")
            // The blocking pool is the JPEG encoder's: it yields to the detector and the
            // control loop (the server's own thread, which answers STOP, is left as it is).
            .on_thread_start(stream::below_the_loop)
            .build()
            .map_err(|source| WebError::Io {
                what: "live view: starting its runtime",
                source,
            })?;
        let shutdown = Arc::new(Notify::new());
        let app = App {
            live: Arc::clone(&live),
            token: options.token.as_deref().map(Arc::from),
            parts: watch::Sender::new(None),
        };
        let resolution = options.resolution;
        let stop = Arc::clone(&shutdown);
        let thread = std::thread::Builder::new()
            .name("web".into())
            .spawn(move || {
                rt.block_on(async move {
                    let listener = match tokio::net::TcpListener::from_std(listener) {
                        Ok(l) => l,
                        Err(e) => {
                            tracing::error!("live view: cannot serve: {e}");
                            return;
                        }
                    };
                    let encoder = tokio::spawn(stream::encoder(
                        Arc::clone(&app.live),
                        app.parts.clone(),
                        resolution,
                    ));
                    let router = router(app);
                    let listener = listener.tap_io(bound_send_buffer);
                    tokio::select! {
                        r = axum::serve(listener, router) => {
                            if let Err(e) = r {
                                tracing::error!("live view: the server stopped: {e}");
                            }
                        }
                        _ = stop.notified() => {}
                    }
                    encoder.abort();
                });
                // Dropping the runtime here ends the connections still open.
            })
            .map_err(|source| WebError::Io {
                what: "live view: starting its thread",
                source,
            })?;
        let shown = if addr.ip().is_unspecified() {
            format!("http://<this host>:{}/", addr.port())
        } else {
            format!("http://{addr}/")
        };
        match (&options.token, options.token_generated) {
            (Some(t), true) => tracing::warn!(
                "live view on {shown}?token={t} (token generated for this run; set [web] token to keep one)"
            ),
            (Some(_), false) => tracing::info!("live view on {shown} (token from [web] token)"),
            (None, _) => tracing::info!("live view on {shown}"),
        }
        Ok(Self {
            addr,
            token: options.token.clone(),
            shutdown,
            thread: Some(thread),
        })
    }

    /// The address it listens on.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The token requests must carry, if any.
    pub fn token(&self) -> Option<&str> {
        self.token.as_deref()
    }

    /// Stops the server and waits for its thread.
    pub fn shutdown(mut self) {
        self.finish();
    }

    fn finish(&mut self) {
        self.shutdown.notify_one();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for WebServer {
    fn drop(&mut self) {
        self.finish();
    }
}

/// The routes.
fn router(app: App) -> Router {
    let guarded = Router::new()
        .route("/stream.mjpg", get(stream_mjpg))
        .route("/api/state", get(state))
        .route("/api/events", get(events))
        .route("/api/resume", post(resume))
        .route_layer(middleware::from_fn_with_state(app.clone(), require_token));
    Router::new()
        .route("/", get(page))
        .route("/api/stop", post(stop))
        .merge(guarded)
        .with_state(app)
}

/// 401 unless the request carries the token (when there is one).
async fn require_token(State(app): State<App>, request: Request, next: Next) -> Response {
    let auth = request
        .headers()
        .get(header::AUTHORIZATION)
        .map(HeaderValue::as_bytes);
    if access::authorized(app.token.as_deref(), auth, request.uri().query()) {
        return next.run(request).await;
    }
    (
        StatusCode::UNAUTHORIZED,
        [(header::WWW_AUTHENTICATE, "Bearer")],
        "a token is needed: Authorization: Bearer TOKEN, or ?token=TOKEN\n",
    )
        .into_response()
}

async fn page() -> Html<&'static str> {
    Html(PAGE)
}

fn json(telemetry: &Telemetry) -> Response {
    match serde_json::to_vec(telemetry) {
        Ok(body) => (
            [
                (header::CONTENT_TYPE, "application/json"),
                (header::CACHE_CONTROL, "no-store"),
            ],
            body,
        )
            .into_response(),
        Err(e) => (StatusCode::INTERNAL_SERVER_ERROR, e.to_string()).into_response(),
    }
}

async fn state(State(app): State<App>) -> Response {
    json(&app.live.state())
}

async fn events(State(app): State<App>) -> impl IntoResponse {
    let mut rx = app.live.subscribe_state();
    // The current snapshot first, then each new one.
    rx.mark_changed();
    let stream = futures_util::stream::unfold(rx, |mut rx| async move {
        rx.changed().await.ok()?;
        let t = rx.borrow_and_update().clone();
        let event = match serde_json::to_string(&*t) {
            Ok(text) => Event::default().data(text),
            Err(_) => Event::default().comment("unserialisable"),
        };
        Some((Ok::<_, std::convert::Infallible>(event), rx))
    });
    Sse::new(stream).keep_alive(KeepAlive::default())
}

/// The most bytes the kernel may hold unsent for one connection (`SO_SNDBUF`; Linux
/// doubles it for its bookkeeping): about one of the stream's parts (`samples/follow`'s
/// first frame is 26 KB as a quality-80 JPEG, measured with Pillow), so a viewer gets the
/// newest frame, not a queue of old ones; 32 KB in flight still carries the stream's 10 parts
/// a second over a link with a round trip of 100 ms (320 KB/s against 260). Without a bound
/// the kernel grows a connection's send buffer up to `net.ipv4.tcp_wmem`'s maximum (4 MiB on
/// Debian's defaults), and a client that stops reading would hold a backlog of old frames
/// instead of getting the newest one when it reads again; with it the stream's writer finds
/// the socket full within a few parts and skips frames for that client (`stream::body`).
pub const SEND_BUFFER_BYTES: usize = 16 * 1024;

/// Bounds an accepted connection's send buffer to [`SEND_BUFFER_BYTES`]; a refusal is
/// logged and the connection served as it is.
fn bound_send_buffer(tcp: &mut tokio::net::TcpStream) {
    if let Err(e) = socket2::SockRef::from(&*tcp).set_send_buffer_size(SEND_BUFFER_BYTES) {
        tracing::debug!("live view: cannot bound a connection's send buffer: {e}");
    }
}

async fn stream_mjpg(State(app): State<App>) -> Response {
    let viewer = app.live.viewer();
    let body: Body = stream::body(app.parts.subscribe(), viewer);
    (
        [
            (
                header::CONTENT_TYPE,
                format!("multipart/x-mixed-replace; boundary={}", stream::BOUNDARY),
            ),
            (header::CACHE_CONTROL, "no-store".to_owned()),
        ],
        body,
    )
        .into_response()
}

async fn stop(State(app): State<App>) -> Response {
    app.live.stop();
    (
        [(header::CONTENT_TYPE, "application/json")],
        "{\"stopped\":true}\n",
    )
        .into_response()
}

async fn resume(State(app): State<App>) -> Response {
    app.live.resume();
    (
        [(header::CONTENT_TYPE, "application/json")],
        "{\"stopped\":false}\n",
    )
        .into_response()
}

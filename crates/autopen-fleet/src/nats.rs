//! Connecting to the NATS server: URL, credentials (user and password, token, creds
//! file) and TLS options, from the URL, flags or environment, and errors that name the
//! server (never its password).

use super::FleetError;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// How to reach and log in to the server.
#[derive(Clone, Debug, Default)]
pub struct NatsOptions {
    /// The server URL (`nats://host:4222`, `tls://…`, credentials may be in it:
    /// `nats://user:pass@host`).
    pub url: String,
    /// User name (with `password`).
    pub user: Option<String>,
    /// Password.
    pub password: Option<String>,
    /// Token.
    pub token: Option<String>,
    /// A `.creds` file (JWT and NKey seed).
    pub creds: Option<PathBuf>,
    /// Root certificate(s) to trust, PEM.
    pub tls_ca: Option<PathBuf>,
    /// Client certificate, PEM (with `tls_key`).
    pub tls_cert: Option<PathBuf>,
    /// Client key, PEM.
    pub tls_key: Option<PathBuf>,
    /// Refuse a connection without TLS.
    pub tls_required: bool,
    /// The client's name as the server shows it.
    pub name: Option<String>,
}

/// A connection and what the server said about our rights since.
#[derive(Clone)]
pub struct Connection {
    /// The client (reconnects by itself).
    pub client: async_nats::Client,
    /// The server, for messages.
    pub server: String,
    /// The last permissions violation the server reported, if any.
    pub violation: Arc<Mutex<Option<String>>>,
    /// When (Unix seconds, this host's clock) the current connection began: the first
    /// connection, or the last reconnection after the server went away.
    pub since: Arc<Mutex<f64>>,
    /// Told on every reconnection (so a worker writes its heartbeat at once).
    pub reconnected: Arc<tokio::sync::Notify>,
}

impl Connection {
    /// When the current connection began (see [`Connection::since`]).
    pub fn connected_since(&self) -> f64 {
        self.since.lock().map(|s| *s).unwrap_or(0.0)
    }
}

impl Connection {
    /// The error for a failed request: a permissions violation when the server reported
    /// one, else what the client said.
    pub fn error(&self, what: &str, message: impl std::fmt::Display) -> FleetError {
        let violation = self.violation.lock().ok().and_then(|v| v.clone());
        match violation {
            Some(v) => FleetError::Forbidden {
                server: self.server.clone(),
                what: what.to_string(),
                message: v,
            },
            None => FleetError::Nats {
                server: self.server.clone(),
                what: what.to_string(),
                message: message.to_string(),
            },
        }
    }
}

/// The URL as messages show it: without a user name, password or token.
pub fn display_server(url: &str) -> String {
    let (scheme, rest) = match url.split_once("://") {
        Some((s, r)) => (format!("{s}://"), r),
        None => (String::new(), url),
    };
    let rest = match rest.rsplit_once('@') {
        Some((_, host)) => host,
        None => rest,
    };
    format!("{scheme}{rest}")
}

/// Credentials in a URL (`nats://user:pass@host`, `nats://token@host`), percent-decoded,
/// and the URL without them: the client takes credentials from its options only.
pub fn split_credentials(url: &str) -> (String, Option<(String, Option<String>)>) {
    let (scheme, rest) = match url.split_once("://") {
        Some((s, r)) => (format!("{s}://"), r),
        None => (String::new(), url),
    };
    let (authority, path) = match rest.find('/') {
        Some(i) => rest.split_at(i),
        None => (rest, ""),
    };
    let Some((info, host)) = authority.rsplit_once('@') else {
        return (url.to_string(), None);
    };
    let creds = match info.split_once(':') {
        Some((u, p)) => (percent_decode(u), Some(percent_decode(p))),
        None => (percent_decode(info), None),
    };
    (format!("{scheme}{host}{path}"), Some(creds))
}

/// `%XX` escapes decoded (others kept as they are).
fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let hex = b
            .get(i + 1..i + 3)
            .and_then(|h| std::str::from_utf8(h).ok());
        match (b[i], hex.and_then(|h| u8::from_str_radix(h, 16).ok())) {
            (b'%', Some(v)) => {
                out.push(v);
                i += 3;
            }
            (c, _) => {
                out.push(c);
                i += 1;
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// Whether a connect error is worth waiting out (the server is not up yet) rather than
/// a mistake that waiting does not mend (credentials, TLS, a malformed URL).
fn transient(kind: async_nats::ConnectErrorKind) -> bool {
    use async_nats::ConnectErrorKind as K;
    matches!(kind, K::Io | K::TimedOut | K::Dns | K::MaxReconnects)
}

/// The client options from ours.
async fn client_options(
    o: &NatsOptions,
    violation: Arc<Mutex<Option<String>>>,
    since: Arc<Mutex<f64>>,
    reconnected: Arc<tokio::sync::Notify>,
) -> Result<async_nats::ConnectOptions, FleetError> {
    let mut c = match &o.creds {
        Some(path) => async_nats::ConnectOptions::with_credentials_file(path)
            .await
            .map_err(|e| FleetError::Options(format!("{}: {e}", path.display())))?,
        None => async_nats::ConnectOptions::new(),
    };
    // flags and environment first, else what the URL carries
    let (_, in_url) = split_credentials(&o.url);
    let (mut user, mut password, mut token) = (o.user.clone(), o.password.clone(), o.token.clone());
    if user.is_none() && password.is_none() && token.is_none() {
        match in_url {
            Some((u, Some(p))) => (user, password) = (Some(u), Some(p)),
            Some((t, None)) => token = Some(t),
            None => {}
        }
    }
    match (&user, &password) {
        (Some(u), Some(p)) => c = c.user_and_password(u.clone(), p.clone()),
        (Some(_), None) | (None, Some(_)) => {
            return Err(FleetError::Options(
                "a user needs a password and a password a user (--user and --password)".into(),
            ));
        }
        (None, None) => {}
    }
    if let Some(t) = &token {
        c = c.token(t.clone());
    }
    if let Some(ca) = &o.tls_ca {
        c = c.add_root_certificates(ca.clone());
    }
    match (&o.tls_cert, &o.tls_key) {
        (Some(cert), Some(key)) => c = c.add_client_certificate(cert.clone(), key.clone()),
        (None, None) => {}
        _ => {
            return Err(FleetError::Options(
                "a client certificate needs its key (--tls-cert and --tls-key)".into(),
            ));
        }
    }
    if o.tls_required {
        c = c.require_tls(true);
    }
    if let Some(n) = &o.name {
        c = c.name(n.clone());
    }
    Ok(c.connection_timeout(Duration::from_secs(3))
        .request_timeout(Some(Duration::from_secs(5)))
        // back soon after a server restart: a tenth of a second more per attempt, at
        // most one second apart (the client's own backoff grows to several seconds,
        // which others would see as a plotter's silence)
        .reconnect_delay_callback(|attempts| {
            Duration::from_millis((100 * attempts as u64).min(1000))
        })
        .event_callback(move |event| {
            let violation = violation.clone();
            let since = since.clone();
            let reconnected = reconnected.clone();
            async move {
                if matches!(event, async_nats::Event::Connected) {
                    if let Ok(mut s) = since.lock() {
                        *s = super::unix_now();
                    }
                    reconnected.notify_waiters();
                }
                if let async_nats::Event::ServerError(async_nats::ServerError::Other(m)) = &event
                    && m.to_ascii_lowercase().contains("permissions violation")
                    && let Ok(mut v) = violation.lock()
                {
                    *v = Some(m.clone());
                }
            }
        }))
}

/// Connect once: a server that does not answer is [`FleetError::Unreachable`].
pub async fn connect(o: &NatsOptions) -> Result<Connection, FleetError> {
    connect_inner(o, None).await
}

/// Connect, waiting for a server that is not up yet (a worker started before it):
/// `waiting` is told once, with the error, and then every attempt is quiet.
pub async fn connect_waiting(
    o: &NatsOptions,
    waiting: &mut (dyn FnMut(&FleetError) + Send),
) -> Result<Connection, FleetError> {
    connect_inner(o, Some(waiting)).await
}

async fn connect_inner(
    o: &NatsOptions,
    mut waiting: Option<&mut (dyn FnMut(&FleetError) + Send)>,
) -> Result<Connection, FleetError> {
    let server = display_server(&o.url);
    let mut told = false;
    let mut pause = Duration::from_millis(100);
    loop {
        let violation = Arc::new(Mutex::new(None));
        let since = Arc::new(Mutex::new(super::unix_now()));
        let reconnected = Arc::new(tokio::sync::Notify::new());
        let opts = client_options(o, violation.clone(), since.clone(), reconnected.clone()).await?;
        match opts.connect(split_credentials(&o.url).0.as_str()).await {
            Ok(client) => {
                if let Ok(mut s) = since.lock() {
                    *s = super::unix_now();
                }
                return Ok(Connection {
                    client,
                    server,
                    violation,
                    since,
                    reconnected,
                });
            }
            Err(e) => {
                let err = connect_error(&server, &e);
                let Some(w) = waiting.as_deref_mut() else {
                    return Err(err);
                };
                if !transient(e.kind()) {
                    return Err(err);
                }
                if !told {
                    w(&err);
                    told = true;
                }
                tokio::time::sleep(pause).await;
                pause = (pause * 2).min(Duration::from_secs(1));
            }
        }
    }
}

/// Our error for a client's connect error.
fn connect_error(server: &str, e: &async_nats::ConnectError) -> FleetError {
    use async_nats::ConnectErrorKind as K;
    let message = e.to_string();
    match e.kind() {
        K::AuthorizationViolation | K::Authentication => FleetError::Unauthorized {
            server: server.to_string(),
            message,
        },
        K::Tls | K::Configuration | K::ServerParse => {
            FleetError::Options(format!("{server}: {message}"))
        }
        _ => FleetError::Unreachable {
            server: server.to_string(),
            message,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_server_is_shown_without_credentials() {
        assert_eq!(
            display_server("nats://me:secret@example:4222"),
            "nats://example:4222"
        );
        assert_eq!(display_server("tok@host:1"), "host:1");
        assert_eq!(display_server("nats://h:4222"), "nats://h:4222");
    }

    #[test]
    fn credentials_come_out_of_the_url() {
        let (url, c) = split_credentials("nats://me:p%40ss@host:4222");
        assert_eq!(url, "nats://host:4222");
        assert_eq!(c, Some(("me".into(), Some("p@ss".into()))));
        let (url, c) = split_credentials("tls://tok@host");
        assert_eq!(
            (url.as_str(), c),
            ("tls://host", Some(("tok".into(), None)))
        );
        assert_eq!(split_credentials("nats://host:1").1, None);
    }
}

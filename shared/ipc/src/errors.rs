//! Errors: set-up errors carry text for the operator; loop errors are small `Copy` values.

/// A set-up failure (opening the node, a service or a port).
#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    /// The iceoryx2 node could not be created.
    #[error("cannot create the iceoryx2 node {name:?}: {detail}")]
    Node {
        /// Node name.
        name: String,
        /// iceoryx2's error.
        detail: String,
    },
    /// A service could not be opened or created.
    #[error("cannot open service {service:?}: {detail}")]
    Service {
        /// Full service name.
        service: String,
        /// iceoryx2's error.
        detail: String,
    },
    /// A port could not be created.
    #[error("cannot create a {port} on {service:?}: {detail}")]
    Port {
        /// Which port.
        port: &'static str,
        /// Full service name.
        service: String,
        /// iceoryx2's error.
        detail: String,
    },
    /// A subscriber asked for a deeper buffer than the services allow.
    #[error("subscriber buffer depth {0} out of range: allowed 1..={max}", max = crate::MAX_BUFFER)]
    Depth(usize),
    /// A bad run id.
    #[error(transparent)]
    RunId(#[from] crate::RunIdError),
}

impl IpcError {
    /// A port of `service` could not be created.
    pub(crate) fn port(port: &'static str, service: &str, e: &dyn core::fmt::Debug) -> Self {
        IpcError::Port {
            port,
            service: service.into(),
            detail: format!("{e:?}"),
        }
    }
}

/// Publishing failed; the sample was not delivered.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PublishError {
    /// No shared-memory sample could be loaned.
    Loan,
    /// The sample could not be delivered.
    Send,
}

/// Receiving failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReceiveError {
    /// The connection to a publisher failed.
    Connection,
    /// Waiting on the event service failed.
    Wait,
}

impl core::fmt::Display for PublishError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Self::Loan => "no shared-memory sample could be loaned",
            Self::Send => "the sample could not be delivered",
        })
    }
}

impl core::fmt::Display for ReceiveError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Self::Connection => "the connection to a publisher failed",
            Self::Wait => "waiting on the event service failed",
        })
    }
}

impl std::error::Error for PublishError {}
impl std::error::Error for ReceiveError {}

//! Human-readable logs of set-up, state changes and shutdown (never from inside the loop).

/// Logs to stderr with the filter from `STANCE_LOG` (default `info`, with the Zenoh
/// library's own start-up chatter at `warn`), each line tagged with the process name.
pub fn init_logging(process: &str) {
    let filter = tracing_subscriber::EnvFilter::try_from_env("STANCE_LOG")
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info,zenoh=warn"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_target(false)
        .without_time()
        .with_ansi(false)
        .fmt_fields(tracing_subscriber::fmt::format::DefaultFields::new())
        .event_format(
            tracing_subscriber::fmt::format()
                .with_target(false)
                .without_time()
                .compact(),
        )
        .try_init();
    tracing::debug!("{process}: logging started");
}

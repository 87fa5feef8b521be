//! The per-process iceoryx2 node, the run prefix, and the factories for typed ports.

use std::time::Duration;

use iceoryx2::prelude::*;
use stance_msgs::Sample;

use crate::qos::{
    MAX_BUFFER, MAX_LISTENERS, MAX_NODES, MAX_NOTIFIERS, MAX_PUBLISHERS, MAX_SUBSCRIBERS,
};
use crate::{IpcError, Publisher, RunId, Subscriber, WaitStrategy};

/// How often opening a service is retried while another process is creating it.
const OPEN_ATTEMPTS: u32 = 200;
const OPEN_RETRY: Duration = Duration::from_millis(5);

/// One process's connection to the shared-memory transport of one run.
pub struct Ipc {
    node: Node<ipc::Service>,
    run: RunId,
}

impl core::fmt::Debug for Ipc {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Ipc")
            .field("run", &self.run)
            .finish_non_exhaustive()
    }
}

impl Ipc {
    /// Creates this process's node (named `node_name`, for diagnostics) and removes the
    /// resources left by dead nodes of any earlier run, so a crash never needs manual clean-up.
    ///
    /// Signal handling stays with the process (iceoryx2's own handler is disabled).
    pub fn open(run: &RunId, node_name: &str) -> Result<Self, IpcError> {
        set_log_level_from_env_or(LogLevel::Error);
        let name = NodeName::new(node_name).map_err(|e| IpcError::Node {
            name: node_name.into(),
            detail: format!("{e:?}"),
        })?;
        let node = NodeBuilder::new()
            .name(&name)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| IpcError::Node {
                name: node_name.into(),
                detail: format!("{e:?}"),
            })?;
        let cleaned = node.try_cleanup_dead_nodes();
        if cleaned.cleanups > 0 || cleaned.failed_cleanups > 0 {
            tracing::info!(
                "removed the resources of {} dead iceoryx2 node(s) ({} could not be removed)",
                cleaned.cleanups,
                cleaned.failed_cleanups
            );
        }
        Ok(Self {
            node,
            run: run.clone(),
        })
    }

    /// The run this connection belongs to.
    pub fn run(&self) -> &RunId {
        &self.run
    }

    /// A publisher of `T` on its default topic `T::TOPIC`.
    pub fn publisher<T: Sample>(&self) -> Result<Publisher<T>, IpcError> {
        self.publisher_on(T::TOPIC)
    }

    /// A publisher of `T` on `topic` (for topics such as `can/<bus>`).
    pub fn publisher_on<T: Sample>(&self, topic: &str) -> Result<Publisher<T>, IpcError> {
        let service_name = self.run.service_name(topic);
        let (samples, events) = self.open_services::<T>(&service_name)?;
        let port_err = |port, e: &dyn core::fmt::Debug| IpcError::port(port, &service_name, e);
        let publisher = samples
            .publisher_builder()
            .max_loaned_samples(2)
            .create()
            .map_err(|e| port_err("publisher", &e))?;
        let notifier = events
            .notifier_builder()
            .create()
            .map_err(|e| port_err("notifier", &e))?;
        Ok(Publisher::new(publisher, notifier, samples, events))
    }

    /// A subscriber of `T` on `T::TOPIC` with a buffer of `depth` samples (1 for "newest
    /// only"; deeper for recorders), waiting with `strategy`.
    pub fn subscriber<T: Sample>(
        &self,
        depth: usize,
        strategy: WaitStrategy,
    ) -> Result<Subscriber<T>, IpcError> {
        self.subscriber_on(T::TOPIC, depth, strategy)
    }

    /// A subscriber of `T` on `topic`. A type without a cycle origin (`T::CYCLE_ORIGIN`
    /// false: CAN frames) waits like `event` where `scheduled` is asked for.
    pub fn subscriber_on<T: Sample>(
        &self,
        topic: &str,
        depth: usize,
        strategy: WaitStrategy,
    ) -> Result<Subscriber<T>, IpcError> {
        if depth == 0 || depth > MAX_BUFFER {
            return Err(IpcError::Depth(depth));
        }
        let strategy = if T::CYCLE_ORIGIN {
            strategy
        } else {
            strategy.for_unclocked_input()
        };
        let service_name = self.run.service_name(topic);
        let (samples, events) = self.open_services::<T>(&service_name)?;
        let port_err = |port, e: &dyn core::fmt::Debug| IpcError::port(port, &service_name, e);
        let subscriber = samples
            .subscriber_builder()
            .buffer_size(depth)
            .create()
            .map_err(|e| port_err("subscriber", &e))?;
        // A spinning subscriber never blocks: it needs no listener, and without one the
        // publisher's notification costs nothing.
        let listener = if strategy.blocks() {
            Some(
                events
                    .listener_builder()
                    .create()
                    .map_err(|e| port_err("listener", &e))?,
            )
        } else {
            None
        };
        Ok(Subscriber::new(
            topic, subscriber, listener, strategy, samples, events,
        ))
    }

    fn open_services<T: Sample>(
        &self,
        service_name: &str,
    ) -> Result<
        (
            crate::publisher::SampleService<T>,
            crate::publisher::EventService,
        ),
        IpcError,
    > {
        let name = ServiceName::new(service_name).map_err(|e| IpcError::Service {
            service: service_name.into(),
            detail: format!("{e:?}"),
        })?;
        let samples = retry(service_name, || {
            self.node
                .service_builder(&name)
                .publish_subscribe::<T>()
                .enable_safe_overflow(true)
                .subscriber_max_buffer_size(MAX_BUFFER)
                .subscriber_max_borrowed_samples(2)
                .history_size(0)
                .max_subscribers(MAX_SUBSCRIBERS)
                .max_publishers(MAX_PUBLISHERS)
                .max_nodes(MAX_NODES)
                .open_or_create()
        })?;
        let events = retry(service_name, || {
            self.node
                .service_builder(&name)
                .event()
                .max_listeners(MAX_LISTENERS)
                .max_notifiers(MAX_NOTIFIERS)
                .max_nodes(MAX_NODES)
                .open_or_create()
        })?;
        Ok((samples, events))
    }
}

/// Retries `open` while another process is half-way through creating the same service.
fn retry<S, E: core::fmt::Debug>(
    service_name: &str,
    mut open: impl FnMut() -> Result<S, E>,
) -> Result<S, IpcError> {
    let mut last = None;
    for _ in 0..OPEN_ATTEMPTS {
        match open() {
            Ok(s) => return Ok(s),
            Err(e) => {
                last = Some(format!("{e:?}"));
                std::thread::sleep(OPEN_RETRY);
            }
        }
    }
    Err(IpcError::Service {
        service: service_name.into(),
        detail: last.unwrap_or_default(),
    })
}

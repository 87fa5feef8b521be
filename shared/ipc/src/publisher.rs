//! Typed publisher: loan a shared-memory sample, write it, send it, notify the listeners.

use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher as RawPublisher;
use iceoryx2::prelude::*;
use stance_msgs::Sample;

use crate::PublishError;

pub(crate) type SampleService<T> =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>;
pub(crate) type EventService = iceoryx2::service::port_factory::event::PortFactory<ipc::Service>;

/// Publishes samples of `T` on one topic of the run.
pub struct Publisher<T: Sample> {
    publisher: RawPublisher<ipc::Service, T, ()>,
    notifier: Notifier<ipc::Service>,
    published: u64,
    failed: u64,
    // The services outlive the ports made from them.
    samples: SampleService<T>,
    _events: EventService,
}

impl<T: Sample> core::fmt::Debug for Publisher<T> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Publisher")
            .field("type", &core::any::type_name::<T>())
            .field("published", &self.published)
            .field("failed", &self.failed)
            .finish()
    }
}

impl<T: Sample> Publisher<T> {
    pub(crate) fn new(
        publisher: RawPublisher<ipc::Service, T, ()>,
        notifier: Notifier<ipc::Service>,
        samples: SampleService<T>,
        events: EventService,
    ) -> Self {
        Self {
            publisher,
            notifier,
            published: 0,
            failed: 0,
            samples,
            _events: events,
        }
    }

    /// Subscribers connected to this topic now (any process, this one's own included).
    pub fn subscribers(&self) -> usize {
        use iceoryx2::service::port_factory::PortFactory;
        self.samples.dynamic_config().number_of_subscribers()
    }

    /// Copies `sample` into a loaned shared-memory sample, sends it and wakes the blocking
    /// subscribers. The header is sent as given (the caller stamps `publish_ns`).
    pub fn publish(&mut self, sample: &T) -> Result<(), PublishError> {
        let result = self.send(sample);
        match result {
            Ok(()) => self.published += 1,
            Err(_) => self.failed += 1,
        }
        result
    }

    fn send(&self, sample: &T) -> Result<(), PublishError> {
        let loaned = self
            .publisher
            .loan_uninit()
            .map_err(|_| PublishError::Loan)?;
        loaned
            .write_payload(*sample)
            .send()
            .map_err(|_| PublishError::Send)?;
        // Only blocking subscribers have listeners; without any (all spinning) the notification
        // would be pure cost (iceoryx2 locks and re-scans its connections on every notify).
        // A failed notification only costs a blocking subscriber its wake-up; it still finds
        // the sample on its next wait (all waits have deadlines), so it is not an error of the
        // publication.
        if self._events.dynamic_config().number_of_listeners() > 0 {
            let _ = self.notifier.notify();
        }
        Ok(())
    }

    /// Samples published.
    pub const fn published(&self) -> u64 {
        self.published
    }

    /// Publications that failed.
    pub const fn failed(&self) -> u64 {
        self.failed
    }
}

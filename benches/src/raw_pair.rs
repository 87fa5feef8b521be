//! iceoryx2 used directly, without stance's transport: the baseline `stance-ipc-bench`
//! compares the stance modes with. One publisher and one subscriber (and, for the event
//! modes, one notifier and one listener) per side, the same 256-byte sample.

use std::time::Duration;

use iceoryx2::prelude::*;
use stance_rt::MonotonicClock;

use crate::payload::{BenchSample, sample};

/// iceoryx2 used directly: the baseline the stance modes are compared with.
pub struct RawPair {
    _node: Node<ipc::Service>,
    publisher: iceoryx2::port::publisher::Publisher<ipc::Service, BenchSample, ()>,
    subscriber: iceoryx2::port::subscriber::Subscriber<ipc::Service, BenchSample, ()>,
    notifier: Option<iceoryx2::port::notifier::Notifier<ipc::Service>>,
    listener: Option<iceoryx2::port::listener::Listener<ipc::Service>>,
}

impl RawPair {
    /// Opens side `me` of pair `id` (publishing on `me`, subscribing to `peer`), with
    /// event notification when `events`; services are retried while the peer creates them.
    pub fn open(id: &str, me: &str, peer: &str, events: bool) -> anyhow::Result<Self> {
        let node = NodeBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()?;
        let svc = |name: &str| -> anyhow::Result<_> {
            let sn = ServiceName::new(&format!("raw/{id}/{name}"))?;
            let mut last = None;
            for _ in 0..200 {
                match node
                    .service_builder(&sn)
                    .publish_subscribe::<BenchSample>()
                    .enable_safe_overflow(true)
                    .open_or_create()
                {
                    Ok(s) => return Ok(s),
                    Err(e) => last = Some(format!("{e:?}")),
                }
                std::thread::sleep(Duration::from_millis(5));
            }
            anyhow::bail!("raw service {name}: {last:?}")
        };
        let ev = |name: &str| -> anyhow::Result<_> {
            let sn = ServiceName::new(&format!("raw/{id}/{name}"))?;
            let mut last = None;
            for _ in 0..200 {
                match node.service_builder(&sn).event().open_or_create() {
                    Ok(s) => return Ok(s),
                    Err(e) => last = Some(format!("{e:?}")),
                }
                std::thread::sleep(Duration::from_millis(5));
            }
            anyhow::bail!("raw event {name}: {last:?}")
        };
        let out = svc(me)?;
        let inp = svc(peer)?;
        let publisher = out.publisher_builder().create()?;
        let subscriber = inp.subscriber_builder().buffer_size(1).create()?;
        let (notifier, listener) = if events {
            (
                Some(ev(me)?.notifier_builder().create()?),
                Some(ev(peer)?.listener_builder().create()?),
            )
        } else {
            (None, None)
        };
        Ok(Self {
            _node: node,
            publisher,
            subscriber,
            notifier,
            listener,
        })
    }

    /// Publishes the sample of round trip `seq` (and notifies, with events).
    pub fn send(&self, seq: u64) -> anyhow::Result<()> {
        self.publisher
            .loan_uninit()?
            .write_payload(sample(seq))
            .send()?;
        if let Some(n) = &self.notifier {
            n.notify()?;
        }
        Ok(())
    }

    /// Waits for the next sample (spinning, or with events blocked on the listener) and
    /// returns its `seq`.
    pub fn wait_any(&self) -> anyhow::Result<u64> {
        loop {
            if let Some(s) = self.subscriber.receive()? {
                return Ok(s.payload().header.seq);
            }
            let Some(l) = &self.listener else {
                core::hint::spin_loop();
                continue;
            };
            // Drop the notifications of samples already taken, then look once more: a sample
            // published from here on leaves a fresh notification, so none is slept through.
            l.try_wait(|_| {})?;
            if let Some(s) = self.subscriber.receive()? {
                return Ok(s.payload().header.seq);
            }
            poll_listener(l)?;
        }
    }

    /// Sends the handshake sample until the peer's comes back.
    pub fn handshake(&mut self) -> anyhow::Result<()> {
        loop {
            self.send(u64::MAX)?;
            let end = MonotonicClock::now() + 20_000_000;
            while MonotonicClock::now() < end {
                if self
                    .subscriber
                    .receive()?
                    .is_some_and(|s| s.payload().header.seq == u64::MAX)
                {
                    return Ok(());
                }
            }
        }
    }

    /// One round trip: sends `seq` and waits for its echo.
    pub fn send_and_wait(&mut self, seq: u64) -> anyhow::Result<bool> {
        self.send(seq)?;
        loop {
            if self.wait_any()? == seq {
                return Ok(true);
            }
        }
    }
}

/// The best blocking wait raw iceoryx2 allows, and the one stance's event wait makes: `ppoll`
/// on the listener's socket (the notification is drained by the next round's `try_wait`).
/// The listener's own `timed_wait` sets `SO_RCVTIMEO`, which the kernel rounds to
/// whole jiffies, and it made the raw baseline 4× slower than stance's event wait (29.7 µs
/// against 7.7 µs round trip p50, issue 16): no baseline at all.
fn poll_listener(
    listener: &iceoryx2::port::listener::Listener<ipc::Service>,
) -> anyhow::Result<()> {
    // SAFETY: the descriptor stays owned by the listener, which outlives this call; it is
    // only polled, never read or closed here.
    let fd = unsafe { listener.file_descriptor().native_handle() };
    // A time-out only so that a peer that went away is noticed by the caller's loop.
    stance_rt::wait_readable(fd, Some(100_000_000))
        .map_err(|e| anyhow::anyhow!("ppoll on the listener failed: errno {}", e.0))?;
    Ok(())
}

//! The broadcast hub: event ids, the backlog a new client starts from, and one bounded queue
//! per connected client.
//!
//! It holds no socket, so the broadcast rules are unit-tested without a network. Publishing
//! frames an event once and hands the same `Arc` to every queue with `try_send`, so it never
//! waits for a client: a client whose queue is full is dropped (it reconnects and resumes from
//! the backlog), and one whose stream has ended is forgotten.

use std::collections::VecDeque;
use std::sync::Arc;
use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};

use super::sse;

/// One published event, framed once for every client.
#[derive(Debug)]
pub(super) struct Event {
    /// Position in this run, from 1.
    pub(super) seq: u64,
    /// The complete SSE message (`id:` and `data:` lines and the blank line).
    pub(super) framed: Box<str>,
}

/// What a new client receives: the backlog to send first, then the live queue.
#[derive(Debug)]
pub(super) struct Subscription {
    /// Recent events, oldest first, that the client has not seen yet.
    pub(super) backlog: Vec<Arc<Event>>,
    /// Live events; disconnected when the client is dropped or the dashboard stops.
    pub(super) events: Receiver<Arc<Event>>,
}

/// Counters since the hub was made.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(super) struct HubCounters {
    /// Events published.
    pub(super) events_published: u64,
    /// Subscriptions made.
    pub(super) subscriptions: u64,
    /// Clients dropped because their queue was full.
    pub(super) dropped_slow: u64,
    /// Clients forgotten because their stream had ended.
    pub(super) departed: u64,
}

/// The broadcast state; see the module docs.
#[derive(Debug)]
pub(super) struct Hub {
    run_id: String,
    next_seq: u64,
    backlog: VecDeque<Arc<Event>>,
    backlog_len: usize,
    queue_len: usize,
    clients: Vec<SyncSender<Arc<Event>>>,
    counters: HubCounters,
}

impl Hub {
    /// A hub whose event ids are `{run_id}.{seq}`, keeping `backlog_len` recent events, with
    /// queues of `queue_len` events per client (at least 1).
    pub(super) fn new(run_id: String, backlog_len: usize, queue_len: usize) -> Self {
        Self {
            run_id,
            next_seq: 1,
            backlog: VecDeque::with_capacity(backlog_len),
            backlog_len,
            queue_len: queue_len.max(1),
            clients: Vec::new(),
            counters: HubCounters::default(),
        }
    }

    /// Frames `data` as the next event, keeps it in the backlog and queues it for every client.
    /// Returns its sequence number.
    pub(super) fn publish(&mut self, data: &str) -> u64 {
        let seq = self.next_seq;
        self.next_seq += 1;
        let id = self.event_id(seq);
        let event = Arc::new(Event { seq, framed: sse::frame(None, Some(&id), data).into() });
        if self.backlog_len > 0 {
            if self.backlog.len() == self.backlog_len {
                self.backlog.pop_front();
            }
            self.backlog.push_back(Arc::clone(&event));
        }
        let counters = &mut self.counters;
        self.clients.retain(|client| match client.try_send(Arc::clone(&event)) {
            Ok(()) => true,
            Err(TrySendError::Full(_)) => {
                counters.dropped_slow += 1;
                tracing::warn!(seq, "dashboard client too slow: dropped (it will reconnect)");
                false
            }
            Err(TrySendError::Disconnected(_)) => {
                counters.departed += 1;
                false
            }
        });
        counters.events_published += 1;
        seq
    }

    /// Registers a client. `last_event_id` is the browser's `Last-Event-ID` header: when it names
    /// an event of this run, the backlog starts after it; otherwise the whole backlog is sent.
    pub(super) fn subscribe(&mut self, last_event_id: Option<&str>) -> Subscription {
        let after_seq = last_event_id.and_then(|id| self.seq_of(id));
        let backlog = self
            .backlog
            .iter()
            .filter(|event| after_seq.is_none_or(|after| event.seq > after))
            .cloned()
            .collect();
        let (sender, events) = mpsc::sync_channel(self.queue_len);
        self.clients.push(sender);
        self.counters.subscriptions += 1;
        Subscription { backlog, events }
    }

    /// Disconnects every client queue, which ends every stream.
    pub(super) fn close_all(&mut self) {
        self.clients.clear();
    }

    /// The id of this run, which prefixes every event id.
    pub(super) fn run_id(&self) -> &str {
        &self.run_id
    }

    /// Counters so far.
    pub(super) fn counters(&self) -> HubCounters {
        self.counters
    }

    /// Client queues currently registered (including ended streams not yet noticed).
    pub(super) fn client_count(&self) -> usize {
        self.clients.len()
    }

    /// Events currently kept for new clients.
    pub(super) fn backlog_count(&self) -> usize {
        self.backlog.len()
    }

    fn event_id(&self, seq: u64) -> String {
        format!("{}.{seq}", self.run_id)
    }

    /// The sequence number in `id` if it is an event id of this run.
    fn seq_of(&self, id: &str) -> Option<u64> {
        let (run_id, seq) = id.trim().rsplit_once('.')?;
        if run_id != self.run_id {
            return None;
        }
        seq.parse().ok()
    }
}

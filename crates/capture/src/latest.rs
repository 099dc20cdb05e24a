//! Latest-frame-wins hand-off from a capture thread to a consumer.
//!
//! [`LatestFrame`] is a one-frame slot: the producer [`publish`](LatestFrame::publish)es each
//! new frame over whatever is there, the consumer [`take`](LatestFrame::take)s the newest one.
//! There is no queue, so a slow consumer never sees stale frames piling up; each frame
//! overwritten before it was taken is counted ([`LatestFrame::dropped`]), and so is each frame
//! the producer could not read ([`LatestFrame::count_unreadable`]): a frame that never reached
//! the consumer is a dropped frame either way.
//!
//! Nothing is copied or allocated per frame: both sides hand in a buffer and get the slot's
//! buffer back (a swap of `Vec`s under a mutex), so three buffers circulate between the
//! producer, the slot and the consumer.
//!
//! [`CaptureThread`] runs a [`FrameSource`] on its own thread into a shared slot.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::{CaptureError, Frame, FrameSource};

#[derive(Debug, Default)]
struct Slot {
    frame: Frame,
    fresh: bool,
    published: u64,
    dropped: u64,
    unreadable: u64,
    source_dropped: u64,
    closed: bool,
}

/// The one-frame slot; see the module docs. Share it with an `Arc`.
#[derive(Debug, Default)]
pub struct LatestFrame {
    slot: Mutex<Slot>,
    ready: Condvar,
}

/// What [`LatestFrame::wait_take`] found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Take {
    /// A new frame is in the consumer's buffer.
    Frame,
    /// No new frame came within the timeout.
    Timeout,
    /// The producer closed the slot and no new frame is left.
    Closed,
}

impl LatestFrame {
    /// An empty slot.
    pub fn new() -> Self {
        Self::default()
    }

    fn lock(&self) -> MutexGuard<'_, Slot> {
        // A panic while holding the lock cannot leave a `Slot` half-updated in a way that
        // matters (every field is assigned whole), so a poisoned lock is used as is.
        self.slot.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Puts `frame` in the slot and gives the slot's previous buffer back in `frame` (its
    /// contents are stale: read the next frame into it). A frame still in the slot that was
    /// never taken is counted as dropped.
    pub fn publish(&self, frame: &mut Frame) {
        let mut slot = self.lock();
        if slot.fresh {
            slot.dropped += 1;
        }
        std::mem::swap(&mut slot.frame, frame);
        slot.fresh = true;
        slot.published += 1;
        drop(slot);
        self.ready.notify_all();
    }

    /// Swaps the newest frame into `frame` if one came since the last take; `false` (and
    /// `frame` untouched) otherwise.
    pub fn take(&self, frame: &mut Frame) -> bool {
        let mut slot = self.lock();
        if !slot.fresh {
            return false;
        }
        std::mem::swap(&mut slot.frame, frame);
        slot.fresh = false;
        true
    }

    /// Like [`LatestFrame::take`], waiting up to `timeout` for a new frame.
    pub fn wait_take(&self, frame: &mut Frame, timeout: Duration) -> Take {
        let deadline = Instant::now() + timeout;
        let mut slot = self.lock();
        loop {
            if slot.fresh {
                std::mem::swap(&mut slot.frame, frame);
                slot.fresh = false;
                return Take::Frame;
            }
            if slot.closed {
                return Take::Closed;
            }
            let now = Instant::now();
            if now >= deadline {
                return Take::Timeout;
            }
            slot = self
                .ready
                .wait_timeout(slot, deadline - now)
                .map(|(g, _)| g)
                .unwrap_or_else(|p| p.into_inner().0);
        }
    }

    /// Marks the end of production: waiting consumers wake up ([`Take::Closed`] once the last
    /// frame is taken).
    pub fn close(&self) {
        self.lock().closed = true;
        self.ready.notify_all();
    }

    /// True once [`LatestFrame::close`] was called.
    pub fn is_closed(&self) -> bool {
        self.lock().closed
    }

    /// Frames published so far.
    pub fn published(&self) -> u64 {
        self.lock().published
    }

    /// Frames that never reached the consumer: overwritten before it took them, or counted
    /// unreadable by the producer.
    pub fn dropped(&self) -> u64 {
        self.lock().dropped
    }

    /// Counts one frame the producer could not read (a corrupt or truncated frame it skipped)
    /// as dropped.
    pub fn count_unreadable(&self) {
        let mut slot = self.lock();
        slot.dropped += 1;
        slot.unreadable += 1;
    }

    /// Records how many frames the source itself has dropped so far
    /// ([`FrameSource::dropped_frames`]: a reconnecting source skips bad frames without
    /// returning them).
    pub fn set_source_dropped(&self, dropped: u64) {
        self.lock().source_dropped = dropped;
    }

    /// Frames that came unreadable (truncated, of the wrong size, undecodable): those the
    /// producer counted ([`LatestFrame::count_unreadable`]) and those the source dropped
    /// itself ([`LatestFrame::set_source_dropped`]).
    pub fn frame_errors(&self) -> u64 {
        let slot = self.lock();
        slot.unreadable + slot.source_dropped
    }
}

/// A [`FrameSource`] read on its own thread into a shared [`LatestFrame`].
///
/// The thread ends when the source ends or fails (the error is returned by
/// [`CaptureThread::stop`]; wrap the source in [`crate::reconnect::Reconnecting`] to ride out
/// faults) or when asked to stop; either way the slot is closed.
#[derive(Debug)]
pub struct CaptureThread {
    slot: Arc<LatestFrame>,
    stop: Arc<AtomicBool>,
    handle: Option<JoinHandle<Result<(), CaptureError>>>,
}

impl CaptureThread {
    /// Starts reading `source` into a new slot.
    pub fn spawn<S: FrameSource + Send + 'static>(mut source: S) -> Self {
        let slot = Arc::new(LatestFrame::new());
        let stop = Arc::new(AtomicBool::new(false));
        let (thread_slot, thread_stop) = (Arc::clone(&slot), Arc::clone(&stop));
        let handle = std::thread::spawn(move || {
            let mut buffer = Frame::default();
            let result = loop {
                if thread_stop.load(Ordering::Relaxed) {
                    break Ok(());
                }
                let read = source.read_into(&mut buffer);
                let dropped = source.dropped_frames();
                if dropped != 0 {
                    thread_slot.set_source_dropped(dropped);
                }
                match read {
                    Ok(()) => thread_slot.publish(&mut buffer),
                    Err(e) if e.is_end_of_stream() => break Ok(()),
                    Err(e) if e.is_frame_error() => thread_slot.count_unreadable(),
                    Err(e) => break Err(e),
                }
            };
            thread_slot.close();
            result
        });
        Self {
            slot,
            stop,
            handle: Some(handle),
        }
    }

    /// The slot the thread publishes into.
    pub fn slot(&self) -> &Arc<LatestFrame> {
        &self.slot
    }

    /// The flag that stops the thread; share it with anything that must stop capture (a
    /// [`crate::reconnect::Reconnecting`] source checks it while it waits).
    pub fn stop_flag(&self) -> &Arc<AtomicBool> {
        &self.stop
    }

    /// Asks the thread to stop after its current read, waits for it, and returns how it
    /// ended.
    pub fn stop(mut self) -> Result<(), CaptureError> {
        self.stop.store(true, Ordering::Relaxed);
        self.join()
    }

    fn join(&mut self) -> Result<(), CaptureError> {
        match self.handle.take().map(JoinHandle::join) {
            Some(Ok(result)) => result,
            // The source panicked: the slot may never have been closed.
            Some(Err(_)) => {
                self.slot.close();
                Err(CaptureError::Stopped)
            }
            None => Ok(()),
        }
    }
}

impl Drop for CaptureThread {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        let _ = self.join();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(v: u8) -> Frame {
        Frame::new(2, 2, vec![v; 4], u64::from(v), Duration::ZERO).unwrap()
    }

    #[test]
    fn latest_wins_and_overwrites_are_counted() {
        let slot = LatestFrame::new();
        let mut out = Frame::default();
        assert!(!slot.take(&mut out));
        let mut f = frame(1);
        slot.publish(&mut f);
        let mut f = frame(2);
        slot.publish(&mut f);
        let mut f = frame(3);
        slot.publish(&mut f);
        assert!(slot.take(&mut out));
        assert_eq!(out.data[0], 3);
        assert!(!slot.take(&mut out));
        assert_eq!((slot.published(), slot.dropped()), (3, 2));
        assert_eq!(
            slot.wait_take(&mut out, Duration::from_millis(5)),
            Take::Timeout
        );
        slot.close();
        assert_eq!(
            slot.wait_take(&mut out, Duration::from_secs(5)),
            Take::Closed
        );
    }

    #[test]
    fn buffers_circulate_instead_of_being_allocated() {
        let slot = LatestFrame::new();
        let mut producer = frame(1);
        let mut consumer = frame(0);
        let mut seen = std::collections::HashSet::new();
        for v in 0..10 {
            producer.data.fill(v);
            seen.insert(producer.data.as_ptr() as usize);
            slot.publish(&mut producer);
            if v % 2 == 0 {
                assert!(slot.take(&mut consumer));
                assert_eq!(consumer.data[0], v);
            }
        }
        // The slot started with an empty buffer; after that only the two frames' buffers
        // (and the slot's first, empty one) go round.
        assert!(seen.len() <= 3, "{} distinct buffers", seen.len());
    }

    struct Counter {
        n: u8,
        end: u8,
    }

    impl FrameSource for Counter {
        fn read_into(&mut self, frame: &mut Frame) -> Result<(), CaptureError> {
            if self.n == self.end {
                return Err(CaptureError::EndOfStream {
                    frames: u64::from(self.n),
                });
            }
            frame.reshape(2, 2);
            frame.data.fill(self.n);
            frame.seq = u64::from(self.n);
            self.n += 1;
            Ok(())
        }
    }

    #[test]
    fn capture_thread_publishes_then_closes() {
        let t = CaptureThread::spawn(Counter { n: 0, end: 50 });
        let slot = Arc::clone(t.slot());
        let mut out = Frame::default();
        let mut last = None;
        loop {
            match slot.wait_take(&mut out, Duration::from_secs(10)) {
                Take::Frame => {
                    if let Some(l) = last {
                        assert!(out.seq > l, "frames go forward");
                    }
                    last = Some(out.seq);
                }
                Take::Closed => break,
                Take::Timeout => panic!("no frame in 10 s"),
            }
        }
        assert_eq!(last, Some(49), "the last frame is never lost");
        assert_eq!(slot.published(), 50);
        t.stop().unwrap();
    }

    /// Every third read is a truncated frame.
    struct Flaky(Counter);

    impl FrameSource for Flaky {
        fn read_into(&mut self, frame: &mut Frame) -> Result<(), CaptureError> {
            if self.0.n % 3 == 2 && self.0.n != self.0.end {
                self.0.n += 1;
                return Err(CaptureError::FrameSize {
                    expected: 4,
                    got: 1,
                });
            }
            self.0.read_into(frame)
        }
    }

    #[test]
    fn unreadable_frames_are_skipped_and_counted_as_dropped() {
        let t = CaptureThread::spawn(Flaky(Counter { n: 0, end: 9 }));
        let slot = Arc::clone(t.slot());
        let deadline = std::time::Instant::now() + Duration::from_secs(10);
        while !slot.is_closed() {
            assert!(
                std::time::Instant::now() < deadline,
                "the source never ended"
            );
            std::thread::yield_now();
        }
        t.stop().unwrap();
        // Reads 2, 5 and 8 failed; 0, 1, 3, 4, 6 and 7 were published, and every published
        // frame but the last was overwritten (nothing took them).
        assert_eq!(slot.published(), 6);
        assert_eq!(slot.dropped(), 3 + 5);
        assert_eq!(slot.frame_errors(), 3);
    }

    /// A source that skips its own bad frames (as `Reconnecting` does) and says so.
    struct Skipping(Counter, u64);

    impl FrameSource for Skipping {
        fn read_into(&mut self, frame: &mut Frame) -> Result<(), CaptureError> {
            self.1 += 1;
            self.0.read_into(frame)
        }

        fn dropped_frames(&self) -> u64 {
            self.1 * 2
        }
    }

    #[test]
    fn the_frames_a_source_drops_itself_are_frame_errors_too() {
        let t = CaptureThread::spawn(Skipping(Counter { n: 0, end: 4 }, 0));
        let slot = Arc::clone(t.slot());
        let deadline = std::time::Instant::now() + Duration::from_secs(10);
        while !slot.is_closed() {
            assert!(std::time::Instant::now() < deadline, "never ended");
            std::thread::yield_now();
        }
        t.stop().unwrap();
        // Five reads (four frames and the end), two skipped frames claimed per read.
        assert_eq!(slot.frame_errors(), 10);
    }
}

//! The serial line in an estimate: when each line of a program, streamed by character
//! counting, has arrived at the controller.
//!
//! A sender that counts characters keeps at most the controller's receive buffer of
//! unacknowledged bytes on the wire (a line always goes when nothing is in flight), and
//! frees a line's bytes when its `ok` is back. Bytes take 10 bits each at the baud rate and
//! half the link's round-trip latency each way. At 115200 baud a 20-byte move takes 1.7 ms
//! to send; handwriting faired into moves of a tenth of a millimetre at 40 mm/s takes
//! 2.5 ms each, so the wire nearly keeps up, and at lower speeds it does not: the planner
//! then runs dry and the machine slows down. Without this model an estimate is the time
//! of an ideal link.

use std::collections::VecDeque;

/// The host's side of a character-counting link, in the controller's clock.
#[derive(Clone, Debug)]
pub struct SerialPace {
    /// Seconds per byte on the wire.
    byte_time: f64,
    /// Seconds from a write to the first bit on the wire, and from an answer to the host.
    one_way: f64,
    /// The controller's receive buffer, bytes (the most the sender keeps in flight).
    rx_buffer: usize,
    /// When the last byte sent so far has arrived.
    wire_free: f64,
    /// When the host may write next: it writes a line once the previous one is written
    /// and there is room.
    host_free: f64,
    /// Lines in flight: when their `ok` reaches the host (`None` until answered), bytes.
    inflight: VecDeque<(Option<f64>, usize)>,
    used: usize,
    /// Bytes of an `ok` answer (`ok\r\n`).
    ok_bytes: usize,
}

impl SerialPace {
    /// A link at `baud` (10 bits per byte) with `latency` seconds round trip to a
    /// controller with `rx_buffer` bytes of receive buffer.
    pub fn new(baud: u32, latency: f64, rx_buffer: usize) -> Self {
        SerialPace {
            byte_time: 10.0 / f64::from(baud.max(1)),
            one_way: latency.max(0.0) / 2.0,
            rx_buffer: rx_buffer.max(1),
            wire_free: 0.0,
            host_free: 0.0,
            inflight: VecDeque::new(),
            used: 0,
            ok_bytes: 4,
        }
    }

    /// The controller answered the oldest unanswered line at `t` (its `ok` is sent then).
    pub fn answered(&mut self, t: f64) {
        let back = t + self.one_way + self.ok_bytes as f64 * self.byte_time;
        if let Some(slot) = self.inflight.iter_mut().find(|(a, _)| a.is_none()) {
            slot.0 = Some(back);
        }
    }

    /// Send the next line of `len` bytes (its newline included) as soon as the flow
    /// control allows; returns when its last byte has arrived at the controller, or
    /// `None` when it needs room that only the answer to an unanswered line can free
    /// (answer it first with [`SerialPace::answered`]).
    pub fn send(&mut self, len: usize) -> Option<f64> {
        let mut at = self.host_free;
        while !self.inflight.is_empty() && self.used + len > self.rx_buffer {
            let (back, bytes) = *self.inflight.front()?;
            at = at.max(back?);
            self.used -= bytes;
            self.inflight.pop_front();
        }
        let arrived = (at + self.one_way).max(self.wire_free) + len as f64 * self.byte_time;
        self.wire_free = arrived;
        self.host_free = at;
        self.inflight.push_back((None, len));
        self.used += len;
        Some(arrived)
    }

    /// Whether a line is waiting for its answer.
    pub fn unanswered(&self) -> bool {
        self.inflight.iter().any(|(a, _)| a.is_none())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_go_back_to_back_while_the_buffer_has_room() {
        // 10 bytes at 10000 baud: 10 ms per line
        let mut p = SerialPace::new(10_000, 0.0, 30);
        assert_eq!(p.send(10), Some(0.01));
        assert!((p.send(10).unwrap() - 0.02).abs() < 1e-12);
        assert!((p.send(10).unwrap() - 0.03).abs() < 1e-12);
        // the fourth needs the first line's room: not before its answer is back
        assert_eq!(p.send(10), None);
        p.answered(0.5);
        let t = p.send(10).unwrap();
        // ok\r\n back at 0.504, then 10 ms on the wire
        assert!((t - 0.514).abs() < 1e-12, "{t}");
    }

    #[test]
    fn a_line_alone_always_goes() {
        let mut p = SerialPace::new(115_200, 0.004, 8);
        let t = p.send(20).unwrap();
        assert!((t - (0.002 + 20.0 * 10.0 / 115_200.0)).abs() < 1e-12);
        p.answered(t);
        assert!(p.send(20).is_some());
    }
}

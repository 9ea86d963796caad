//! The byte channel between the host and a controller: a real serial port or the
//! simulator's wire, both behind [`Link`], so the streamer runs unchanged against either
//! (and against the simulator in virtual time, deterministically).

use super::DeviceError;
use std::time::Duration;

/// A bidirectional byte link with timed reads and its own clock.
pub trait Link {
    /// Send bytes (returns once they are handed to the link).
    fn write(&mut self, data: &[u8]) -> Result<(), DeviceError>;
    /// Read what arrives within `timeout` into `buf`; `Ok(0)` when nothing came.
    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize, DeviceError>;
    /// Seconds on the link's clock: wall time for ports, virtual time for the simulator.
    fn now(&self) -> f64;
    /// A name for messages (the port path).
    fn name(&self) -> String;
}

/// Longest line a controller sends that the reader keeps (GRBL's longest, a full status
/// report or a `$$` setting, is under 100 bytes): a longer one is noise, and keeping it
/// would let a babbling device grow the reader without bound.
pub const MAX_LINE: usize = 256;

/// Splits a link's byte stream into lines (`\n`, dropping `\r`), keeping partial lines.
///
/// Bytes that no controller sends (control characters, bytes that are not UTF-8 text)
/// and lines longer than [`MAX_LINE`] are not returned as lines: the first such fault is
/// kept for [`LineReader::take_fault`], so a streamer can stop on it instead of waiting
/// for an answer that was garbled.
#[derive(Debug, Default)]
pub struct LineReader {
    partial: Vec<u8>,
    /// The partial line grew past [`MAX_LINE`]: its bytes are dropped up to the next `\n`.
    overlong: bool,
    ready: std::collections::VecDeque<String>,
    fault: Option<String>,
}

/// Up to 40 bytes of `raw`, printable, for an error message.
fn excerpt(raw: &[u8]) -> String {
    let head: String = raw
        .iter()
        .take(40)
        .flat_map(|&b| std::ascii::escape_default(b))
        .map(char::from)
        .collect();
    if raw.len() > 40 {
        format!("\"{head}…\"")
    } else {
        format!("\"{head}\"")
    }
}

impl LineReader {
    /// An empty reader.
    pub fn new() -> Self {
        LineReader::default()
    }

    /// Feed received bytes.
    pub fn push(&mut self, data: &[u8]) {
        for &b in data {
            match b {
                b'\n' => self.end_line(),
                b'\r' => {}
                _ if self.overlong => {}
                _ if self.partial.len() >= MAX_LINE => {
                    self.note_fault(format!(
                        "a line longer than {MAX_LINE} bytes ({})",
                        excerpt(&self.partial)
                    ));
                    self.partial.clear();
                    self.overlong = true;
                }
                _ => self.partial.push(b),
            }
        }
    }

    /// A line ended: keep it when it is text, note the fault when it is not.
    fn end_line(&mut self) {
        let raw = std::mem::take(&mut self.partial);
        if std::mem::take(&mut self.overlong) {
            return;
        }
        let control = raw.iter().any(|&b| (b < 0x20 && b != b'\t') || b == 0x7f);
        match std::str::from_utf8(&raw) {
            Ok(text) if !control => {
                let line = text.trim();
                if !line.is_empty() {
                    self.ready.push_back(line.to_string());
                }
            }
            _ => self.note_fault(format!("bytes that are not text ({})", excerpt(&raw))),
        }
    }

    fn note_fault(&mut self, what: String) {
        if self.fault.is_none() {
            self.fault = Some(what);
        }
    }

    /// The first garbled input since the last call (bad bytes or an overlong line), if
    /// any, described for an error message.
    pub fn take_fault(&mut self) -> Option<String> {
        self.fault.take()
    }

    /// The next complete line, if any.
    pub fn next_line(&mut self) -> Option<String> {
        self.ready.pop_front()
    }

    /// Read from `link` until a complete line is available or the link clock reaches `end`.
    pub fn read_until(
        &mut self,
        link: &mut dyn Link,
        end: f64,
    ) -> Result<Option<String>, DeviceError> {
        let left = end - link.now();
        self.read_line(link, Duration::from_secs_f64(left.max(0.0)))
    }

    /// Read from `link` until a complete line is available or `timeout` passes.
    pub fn read_line(
        &mut self,
        link: &mut dyn Link,
        timeout: Duration,
    ) -> Result<Option<String>, DeviceError> {
        if let Some(l) = self.next_line() {
            return Ok(Some(l));
        }
        let end = link.now() + timeout.as_secs_f64();
        let mut buf = [0u8; 256];
        loop {
            let left = end - link.now();
            if left <= 1e-6 {
                return Ok(None);
            }
            let n = link.read(&mut buf, Duration::from_secs_f64(left))?;
            self.push(&buf[..n]);
            if let Some(l) = self.next_line() {
                return Ok(Some(l));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splits_lines_across_chunks() {
        let mut r = LineReader::new();
        r.push(b"o");
        assert_eq!(r.next_line(), None);
        r.push(b"k\r\nerror:2\r\n\r\n<Idle");
        assert_eq!(r.next_line().as_deref(), Some("ok"));
        assert_eq!(r.next_line().as_deref(), Some("error:2"));
        assert_eq!(r.next_line(), None);
        r.push(b">\n");
        assert_eq!(r.next_line().as_deref(), Some("<Idle>"));
        assert_eq!(r.take_fault(), None);
    }

    #[test]
    fn noise_and_overlong_lines_are_faults_not_lines_and_memory_stays_bounded() {
        let mut r = LineReader::new();
        r.push(b"o\xffk\n");
        assert_eq!(r.next_line(), None);
        let f = r.take_fault().unwrap();
        assert!(f.contains("not text") && f.contains("\\xff"), "{f}");
        r.push(b"\x01\x02ok\n");
        assert_eq!(r.next_line(), None);
        assert!(r.take_fault().is_some());
        // 8 MB without a line end: kept to MAX_LINE, reported once, then resynchronised
        let chunk = vec![b'A'; 1 << 16];
        for _ in 0..128 {
            r.push(&chunk);
            assert!(r.partial.len() <= MAX_LINE);
        }
        let f = r.take_fault().unwrap();
        assert!(f.contains("longer than 256"), "{f}");
        assert_eq!(r.take_fault(), None);
        r.push(b"AAA\nok\n");
        assert_eq!(r.next_line().as_deref(), Some("ok"));
        assert_eq!(r.next_line(), None);
    }
}

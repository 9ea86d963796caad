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

/// Splits a link's byte stream into lines (`\n`, dropping `\r`), keeping partial lines.
#[derive(Debug, Default)]
pub struct LineReader {
    partial: Vec<u8>,
    ready: std::collections::VecDeque<String>,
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
                b'\n' => {
                    let line = String::from_utf8_lossy(&self.partial).trim().to_string();
                    self.partial.clear();
                    if !line.is_empty() {
                        self.ready.push_back(line);
                    }
                }
                b'\r' => {}
                _ => self.partial.push(b),
            }
        }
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
    }
}

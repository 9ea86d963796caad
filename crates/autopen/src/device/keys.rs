//! Keyboard control of a running job, apart from any terminal: a [`KeySource`] gives the
//! keys pressed (the terminal is one source, in the command line; a script or a channel
//! are others), [`request`] turns them into the streamer's requests — space holds
//! (`!`) and resumes (`~`), `q` or Ctrl-C stops the job (hold, soft reset, pen up) — and
//! [`KeyProgress`] is a [`Progress`] that asks a key source at every update, so that the
//! same key handling runs against a plotter, the simulator, or a test.

use super::stream::{Control, Progress, ProgressInfo};
use std::sync::mpsc::Receiver;

/// A key that means something to a running job.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Key {
    /// A character key.
    Char(char),
    /// Ctrl-C (read as a key in raw mode, not as a signal).
    CtrlC,
}

/// Where keys come from.
pub trait KeySource {
    /// The next key pressed since the last call, if any; never blocks. `info` is where the
    /// job is (a scripted source may press keys at given times or lines).
    fn poll(&mut self, info: &ProgressInfo) -> Option<Key>;
}

/// Keys sent over a channel (from another thread, or queued up by a test).
pub struct ChannelKeys(pub Receiver<Key>);

impl KeySource for ChannelKeys {
    fn poll(&mut self, _info: &ProgressInfo) -> Option<Key> {
        // nothing sent yet, or the sender gone: no key
        self.0.try_recv().ok()
    }
}

/// Keys pressed at given link-clock times (seconds since streaming began), in order.
pub struct ScriptedKeys {
    keys: std::collections::VecDeque<(f64, Key)>,
}

impl ScriptedKeys {
    /// Press each key once the job's elapsed time reaches its time.
    pub fn new(keys: &[(f64, Key)]) -> Self {
        ScriptedKeys {
            keys: keys.iter().copied().collect(),
        }
    }

    /// Keys not pressed yet.
    pub fn pending(&self) -> usize {
        self.keys.len()
    }
}

impl KeySource for ScriptedKeys {
    fn poll(&mut self, info: &ProgressInfo) -> Option<Key> {
        let &(t, k) = self.keys.front()?;
        if info.elapsed >= t {
            self.keys.pop_front();
            Some(k)
        } else {
            None
        }
    }
}

/// The request a key makes: space resumes a held job and holds a running one (going by
/// the streamer's view, [`ProgressInfo::holding`], so a hold GRBL ignored in Idle does not
/// leave the key out of step); `q`, `Q` and Ctrl-C stop the job; other keys do nothing.
pub fn request(key: Key, info: &ProgressInfo) -> Option<Control> {
    match key {
        Key::Char(' ') if info.holding => Some(Control::Resume),
        Key::Char(' ') => Some(Control::Hold),
        Key::Char('q' | 'Q') | Key::CtrlC => Some(Control::Abort),
        Key::Char(_) => None,
    }
}

/// A [`Progress`] that reads keys from a source and shows nothing else.
pub struct KeyProgress<S: KeySource> {
    /// The key source.
    pub source: S,
    /// Requests made, with the elapsed time when they were made.
    pub requests: Vec<(f64, Control)>,
    /// Messages from the streamer and the controller.
    pub messages: Vec<String>,
}

impl<S: KeySource> KeyProgress<S> {
    /// Keys from `source`.
    pub fn new(source: S) -> Self {
        KeyProgress {
            source,
            requests: Vec::new(),
            messages: Vec::new(),
        }
    }
}

/// The request the next key from `source` makes, if any (keys that mean nothing are
/// skipped).
pub fn next_request(source: &mut dyn KeySource, info: &ProgressInfo) -> Option<Control> {
    while let Some(k) = source.poll(info) {
        if let Some(c) = request(k, info) {
            return Some(c);
        }
    }
    None
}

impl<S: KeySource> Progress for KeyProgress<S> {
    fn update(&mut self, info: &ProgressInfo) -> Option<Control> {
        let c = next_request(&mut self.source, info)?;
        self.requests.push((info.elapsed, c));
        Some(c)
    }

    fn message(&mut self, text: &str) {
        self.messages.push(text.to_string());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn info(elapsed: f64, holding: bool) -> ProgressInfo {
        ProgressInfo {
            acked: 0,
            total: 10,
            elapsed,
            status: None,
            holding,
        }
    }

    #[test]
    fn keys_make_requests() {
        let (run, held) = (info(0.0, false), info(0.0, true));
        assert_eq!(request(Key::Char(' '), &run), Some(Control::Hold));
        assert_eq!(request(Key::Char(' '), &held), Some(Control::Resume));
        for k in [Key::Char('q'), Key::Char('Q'), Key::CtrlC] {
            assert_eq!(request(k, &run), Some(Control::Abort));
            assert_eq!(request(k, &held), Some(Control::Abort));
        }
        assert_eq!(request(Key::Char('x'), &run), None);
    }

    #[test]
    fn sources_give_their_keys() {
        let mut s = ScriptedKeys::new(&[(1.0, Key::Char(' ')), (2.0, Key::Char('q'))]);
        assert_eq!(s.poll(&info(0.5, false)), None);
        assert_eq!(s.poll(&info(1.5, false)), Some(Key::Char(' ')));
        assert_eq!(s.poll(&info(1.6, false)), None);
        assert_eq!(s.poll(&info(9.0, false)), Some(Key::Char('q')));
        assert_eq!(s.pending(), 0);
        let (tx, rx) = std::sync::mpsc::channel();
        let mut p = KeyProgress::new(ChannelKeys(rx));
        tx.send(Key::Char('a')).unwrap();
        tx.send(Key::Char(' ')).unwrap();
        assert_eq!(p.update(&info(0.0, false)), Some(Control::Hold));
        assert_eq!(p.update(&info(0.1, false)), None);
        drop(tx);
        assert_eq!(p.update(&info(0.2, false)), None);
        assert_eq!(p.requests, vec![(0.0, Control::Hold)]);
    }
}

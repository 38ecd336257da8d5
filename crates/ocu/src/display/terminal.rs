//! The real terminal: raw mode and the alternate screen for the lifetime of a [`Tui`],
//! restored on drop (and by ratatui's panic hook), and key events read without blocking
//! longer than asked.

use std::io;
use std::time::Duration;

use ratatui::DefaultTerminal;
use ratatui::crossterm::event::{self, Event, KeyEvent};

use super::{Snapshot, draw};

/// The terminal UI.
#[derive(Debug)]
pub struct Tui {
    terminal: DefaultTerminal,
}

impl Tui {
    /// Enter raw mode and the alternate screen.
    pub fn start() -> io::Result<Self> {
        Ok(Self {
            terminal: ratatui::try_init()?,
        })
    }

    /// Draw one frame.
    pub fn draw(&mut self, snap: &Snapshot) -> io::Result<()> {
        self.terminal.draw(|f| draw(f, snap)).map(|_| ())
    }

    /// Key events that arrive within `timeout` (returns early once one arrives, then
    /// drains what else is queued).
    pub fn keys(&mut self, timeout: Duration) -> io::Result<Vec<KeyEvent>> {
        let mut out = Vec::new();
        let mut wait = timeout;
        while event::poll(wait)? {
            if let Event::Key(k) = event::read()? {
                out.push(k);
            }
            wait = Duration::ZERO;
        }
        Ok(out)
    }
}

impl Drop for Tui {
    fn drop(&mut self) {
        ratatui::restore();
    }
}

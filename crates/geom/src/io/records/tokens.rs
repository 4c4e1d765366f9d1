//! Whitespace-separated tokens of a byte stream, read a block at a time.
//!
//! Shared by the ascii PLY transcoder and the ascii PCD reader: both walk a
//! body of numbers and report errors by file line.

/// A token longer than this is no number: stop growing the buffer for it.
const MAX_TOKEN_BYTES: usize = 1 << 16;

/// Bytes read from the source at a time.
const READ_BYTES: usize = 1 << 16;

/// Whitespace-separated tokens of a byte stream, with the line each is on.
///
/// Reads its source a block at a time, so a file of any size is tokenized in
/// bounded memory. A read error ends the tokens as the end of the file would;
/// the caller then asks [`Tokens::take_io_error`] so it reports the error, not
/// a truncated file.
pub(crate) struct Tokens<R> {
    source: R,
    buf: Vec<u8>,
    pos: usize,
    end: usize,
    eof: bool,
    io_error: Option<std::io::Error>,
    /// Line the scan position is on.
    scan_line: usize,
    /// Line of the last token returned: where an error is.
    line: usize,
}

impl<R: std::io::Read> Tokens<R> {
    /// Tokens of `source`, whose first line is file line `first_line`.
    pub(crate) fn new(source: R, first_line: usize) -> Self {
        Tokens {
            source,
            buf: vec![0; READ_BYTES],
            pos: 0,
            end: 0,
            eof: false,
            io_error: None,
            scan_line: first_line,
            line: first_line,
        }
    }

    /// The file line of the last token returned.
    pub(crate) fn line(&self) -> usize {
        self.line
    }

    /// The read error that ended the tokens early, if one did.
    pub(crate) fn take_io_error(&mut self) -> Option<std::io::Error> {
        self.io_error.take()
    }

    /// Reads more after `end`, keeping `buf[pos..end]`; false at the end.
    fn refill(&mut self) -> bool {
        if self.eof {
            return false;
        }
        if self.pos > 0 {
            self.buf.copy_within(self.pos..self.end, 0);
            self.end -= self.pos;
            self.pos = 0;
        }
        if self.end == self.buf.len() {
            if self.buf.len() >= MAX_TOKEN_BYTES + READ_BYTES {
                // A "token" this long is no number: hand it out cut, and let
                // the parser say it is not one.
                return false;
            }
            self.buf.resize(self.buf.len() + READ_BYTES, 0);
        }
        loop {
            match self.source.read(&mut self.buf[self.end..]) {
                Ok(0) => {
                    self.eof = true;
                    return false;
                }
                Ok(n) => {
                    self.end += n;
                    return true;
                }
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => {
                    self.io_error = Some(e);
                    self.eof = true;
                    return false;
                }
            }
        }
    }

    pub(crate) fn next_token(&mut self) -> Option<&[u8]> {
        loop {
            while self.pos < self.end && self.buf[self.pos].is_ascii_whitespace() {
                if self.buf[self.pos] == b'\n' {
                    self.scan_line += 1;
                }
                self.pos += 1;
            }
            if self.pos < self.end || !self.refill() {
                break;
            }
        }
        let mut len = 0;
        loop {
            while self.pos + len < self.end && !self.buf[self.pos + len].is_ascii_whitespace() {
                len += 1;
            }
            if self.pos + len < self.end {
                break;
            }
            // The token runs to the end of the buffer: refill keeps it and reads on.
            if !self.refill() {
                break;
            }
        }
        if len == 0 {
            return None;
        }
        self.line = self.scan_line;
        let token = &self.buf[self.pos..self.pos + len];
        self.pos += len;
        Some(token)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_track_lines() {
        let mut t = Tokens::new(&b"  a b\n\n c\r\n"[..], 10);
        assert_eq!(t.next_token(), Some(&b"a"[..]));
        assert_eq!(t.next_token(), Some(&b"b"[..]));
        assert_eq!(t.line(), 10);
        assert_eq!(t.next_token(), Some(&b"c"[..]));
        assert_eq!(t.line(), 12);
        assert_eq!(t.next_token(), None);
    }

    /// A source that hands out one byte per read, so every token crosses a refill.
    struct Trickle<'a>(&'a [u8]);

    impl std::io::Read for Trickle<'_> {
        fn read(&mut self, out: &mut [u8]) -> std::io::Result<usize> {
            let Some((&b, rest)) = self.0.split_first() else {
                return Ok(0);
            };
            out[0] = b;
            self.0 = rest;
            Ok(1)
        }
    }

    #[test]
    fn tokens_split_across_reads_come_out_whole() {
        let text = b"12.5 -3\n\n4e2  x\n";
        let mut whole = Tokens::new(&text[..], 1);
        let mut trickle = Tokens::new(Trickle(text), 1);
        loop {
            let a = whole.next_token().map(<[u8]>::to_vec);
            let b = trickle.next_token().map(<[u8]>::to_vec);
            assert_eq!(a, b);
            assert_eq!(whole.line(), trickle.line());
            if a.is_none() {
                break;
            }
        }
        assert_eq!(trickle.line(), 3);
    }
}

//! Positional writes into an output file: several threads write their parts of one file at
//! once (each at its own offset, no shared cursor), and a buffered writer can leave holes for
//! the parts written later ([`Positioned::skip`]).

use std::io::Write;

/// Positional write of all of `bytes` at `offset`.
pub(crate) fn write_all_at(file: &std::fs::File, bytes: &[u8], offset: u64) -> std::io::Result<()> {
    #[cfg(unix)]
    return std::os::unix::fs::FileExt::write_all_at(file, bytes, offset);
    #[cfg(windows)]
    {
        let (mut bytes, mut offset) = (bytes, offset);
        while !bytes.is_empty() {
            let n = std::os::windows::fs::FileExt::seek_write(file, bytes, offset)?;
            bytes = &bytes[n..];
            offset += n as u64;
        }
        Ok(())
    }
}

/// A buffered writer at a position of a file, which can leave holes ([`Positioned::skip`]).
pub(crate) struct Positioned<'a> {
    pub(crate) file: &'a std::fs::File,
    pub(crate) at: u64,
    buf: Vec<u8>,
}

impl<'a> Positioned<'a> {
    pub(crate) fn new(file: &'a std::fs::File, at: u64) -> Self {
        Positioned { file, at, buf: Vec::with_capacity(1 << 20) }
    }

    /// Leaves `n` bytes as they are (written later, or zeros).
    pub(crate) fn skip(&mut self, n: usize) -> std::io::Result<()> {
        self.flush()?;
        self.at += n as u64;
        Ok(())
    }
}

impl Write for Positioned<'_> {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        if self.buf.len() + b.len() > self.buf.capacity() {
            self.flush()?;
        }
        if b.len() >= self.buf.capacity() {
            write_all_at(self.file, b, self.at)?;
            self.at += b.len() as u64;
        } else {
            self.buf.extend_from_slice(b);
        }
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        write_all_at(self.file, &self.buf, self.at)?;
        self.at += self.buf.len() as u64;
        self.buf.clear();
        Ok(())
    }
}

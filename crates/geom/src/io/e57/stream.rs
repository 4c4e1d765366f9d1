//! One scan's binary section: a compressed-vector section of data packets, each
//! carrying the next bytes of one bit stream per prototype field. [`Section`]
//! reads the packets a window at a time and appends the bytes of the fields the
//! reader keeps to their [`BitStream`]s; the rest are skipped uncopied.
//!
//! Every length comes from the file, so each is checked against the packet and
//! the section it sits in before it is used.

use super::paged::PagedFile;

/// Logical bytes of packets read per window (≈ 0.5–1 M points of doubles).
const WINDOW_BYTES: u64 = 16 << 20;

const SECTION_HEADER_BYTES: u64 = 32;
const DATA_PACKET: u8 = 1;
const INDEX_PACKET: u8 = 0;
const IGNORED_PACKET: u8 = 2;

/// The bytes of one field's values read so far, `bits` bits a value, packed
/// least significant bit first; `bit_pos` is the first value not yet decoded.
#[derive(Debug, Default)]
pub(super) struct BitStream {
    pub bytes: Vec<u8>,
    pub bit_pos: u64,
    /// 0 for a field whose minimum equals its maximum: every value is that one
    /// and the stream holds no bytes.
    pub bits: u64,
}

impl BitStream {
    /// Whole values not yet decoded.
    pub fn available(&self) -> u64 {
        match self.bits {
            0 => u64::MAX,
            bits => (self.bytes.len() as u64 * 8).saturating_sub(self.bit_pos) / bits,
        }
    }

    /// Forgets the next `n` values (after decoding them).
    pub fn consume(&mut self, n: u64) {
        self.bit_pos += n * self.bits;
        let whole_bytes = (self.bit_pos / 8) as usize;
        self.bytes.drain(..whole_bytes.min(self.bytes.len()));
        self.bit_pos %= 8;
    }

    /// The raw bits of value `i` after `bit_pos` (values past the data read as 0;
    /// callers decode only [`BitStream::available`] ones).
    #[inline]
    pub fn raw(&self, i: u64) -> u64 {
        let p = self.bit_pos + i * self.bits;
        let at = (p / 8) as usize;
        let shift = (p % 8) as u32;
        let window = match self.bytes.get(at..at + 16) {
            Some(b) => {
                let mut w = [0u8; 16];
                w.copy_from_slice(b);
                u128::from_le_bytes(w)
            }
            None => {
                let mut w = [0u8; 16];
                let tail = self.bytes.get(at..).unwrap_or(&[]);
                w[..tail.len().min(16)].copy_from_slice(&tail[..tail.len().min(16)]);
                u128::from_le_bytes(w)
            }
        };
        let mask = if self.bits >= 64 {
            u64::MAX
        } else {
            (1u64 << self.bits) - 1
        };
        ((window >> shift) as u64) & mask
    }
}

/// Reading one scan's packets.
pub(super) struct Section {
    /// Logical offset of the next byte to read from the file.
    next: u64,
    /// Logical end of the section.
    end: u64,
    /// Bytes read but not yet parsed (the start of a packet cut by the window).
    pending: Vec<u8>,
    /// Per prototype field: its stream, or `None` when the reader does not keep it.
    pub streams: Vec<Option<BitStream>>,
}

impl Section {
    /// Opens the section whose header is at physical offset `file_offset`;
    /// `streams` has one entry per prototype field.
    pub fn open(
        file: &mut PagedFile,
        file_offset: u64,
        streams: Vec<Option<BitStream>>,
    ) -> Result<Section, String> {
        let start = file.logical(file_offset);
        let mut h = Vec::with_capacity(SECTION_HEADER_BYTES as usize);
        file.read_logical(start, SECTION_HEADER_BYTES, &mut h)?;
        let u64_at = |at: usize| {
            let mut b = [0u8; 8];
            b.copy_from_slice(&h[at..at + 8]);
            u64::from_le_bytes(b)
        };
        if h[0] != 1 {
            return Err(format!(
                "binary section at byte offset {file_offset} is not a compressed vector (section id {})",
                h[0]
            ));
        }
        let length = u64_at(8);
        let end = start
            .checked_add(length)
            .filter(|&e| e <= file.logical_len())
            .ok_or_else(|| {
                format!("file is truncated: the binary section at byte offset {file_offset} claims {length} bytes, past the end of the file")
            })?;
        // A data offset outside the section means no packets (empty scans are
        // written so); a scan that claims records then fails for want of data.
        let data = file.logical(u64_at(16));
        let data = if data < start + SECTION_HEADER_BYTES || data > end {
            end
        } else {
            data
        };
        Ok(Section {
            next: data,
            end,
            pending: Vec::new(),
            streams,
        })
    }

    /// Reads the next window of packets into the streams. `false` once the
    /// section has no more bytes.
    pub fn fill(&mut self, file: &mut PagedFile) -> Result<bool, String> {
        if self.next >= self.end {
            return Ok(false);
        }
        let len = WINDOW_BYTES.min(self.end - self.next);
        file.read_logical(self.next, len, &mut self.pending)?;
        self.next += len;
        let at_end = self.next >= self.end;
        let mut at = 0;
        while let Some(packet_len) = self.next_packet_len(at, at_end)? {
            let packet = &self.pending[at..at + packet_len];
            if packet[0] == DATA_PACKET {
                append_data_packet(packet, &mut self.streams)?;
            }
            at += packet_len;
        }
        self.pending.drain(..at);
        Ok(true)
    }

    /// The length of the complete packet at `at` in `pending`, `None` when the
    /// window ends first (or, at the section's end, nothing is left).
    fn next_packet_len(&self, at: usize, at_end: bool) -> Result<Option<usize>, String> {
        let rest = &self.pending[at..];
        if rest.len() < 4 {
            return Ok(None); // Padding at the section's end, or a header cut by the window.
        }
        if ![DATA_PACKET, INDEX_PACKET, IGNORED_PACKET].contains(&rest[0]) {
            if at_end && rest.iter().all(|&b| b == 0) {
                return Ok(None);
            }
            return Err(format!(
                "unknown packet type {} in a binary section",
                rest[0]
            ));
        }
        let len = usize::from(u16::from_le_bytes([rest[2], rest[3]])) + 1;
        if !len.is_multiple_of(4) {
            return Err(format!("packet length {len} is not a multiple of 4"));
        }
        if len > rest.len() {
            if at_end {
                return Err(format!(
                    "file is truncated or corrupt: a {len}-byte packet runs past the end of its section"
                ));
            }
            return Ok(None);
        }
        Ok(Some(len))
    }
}

/// A data packet: 6-byte header, one `u16` buffer length per stream, the buffers.
fn append_data_packet(packet: &[u8], streams: &mut [Option<BitStream>]) -> Result<(), String> {
    if packet.len() < 6 {
        return Err("data packet shorter than its header".into());
    }
    let count = usize::from(u16::from_le_bytes([packet[4], packet[5]]));
    if count != streams.len() {
        return Err(format!(
            "data packet has {count} byte streams, the prototype {} fields",
            streams.len()
        ));
    }
    let lengths_end = 6 + 2 * count;
    let lengths = packet
        .get(6..lengths_end)
        .ok_or("data packet too short for its buffer lengths")?;
    let mut at = lengths_end;
    for (k, stream) in streams.iter_mut().enumerate() {
        let len = usize::from(u16::from_le_bytes([lengths[2 * k], lengths[2 * k + 1]]));
        let buffer = packet
            .get(at..at + len)
            .ok_or("data packet buffers run past the packet's end")?;
        if let Some(s) = stream {
            s.bytes.extend_from_slice(buffer);
        }
        at += len;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bit_streams_read_values_across_byte_boundaries() {
        // Values 0..20 packed 5 bits each.
        let bits = 5u64;
        let mut bytes = vec![0u8; 20 * 5 / 8 + 1];
        for v in 0..20u64 {
            for b in 0..bits {
                if v >> b & 1 == 1 {
                    let p = v * bits + b;
                    bytes[(p / 8) as usize] |= 1 << (p % 8);
                }
            }
        }
        let mut s = BitStream {
            bytes,
            bit_pos: 0,
            bits,
        };
        assert_eq!(s.available(), 20);
        assert_eq!(
            (0..20).map(|i| s.raw(i)).collect::<Vec<_>>(),
            (0..20).collect::<Vec<_>>()
        );
        s.consume(7);
        assert_eq!(s.raw(0), 7);
        assert_eq!(s.available(), 13);
    }
}

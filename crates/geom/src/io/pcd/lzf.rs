//! LZF decompression (Marc Lehmann's liblzf format, as PCL's `binary_compressed` uses).
//!
//! Written here rather than taken from a crate so every read is bounds-checked
//! against both buffers and the output can never outgrow the size the file
//! declares: a corrupt or hostile stream is an error, never a panic or a huge
//! allocation.

/// The most one compressed byte can expand to: a 3-byte back-reference copies
/// at most 264 bytes. A declared size above this ratio is a lie.
pub(crate) const MAX_EXPANSION: usize = 88;

/// Decompresses `input`, which must expand to exactly `out_len` bytes.
pub(crate) fn decompress(input: &[u8], out_len: usize) -> Result<Vec<u8>, String> {
    if out_len / MAX_EXPANSION > input.len() {
        return Err(format!(
            "LZF: {} compressed bytes cannot expand to the declared {out_len} bytes",
            input.len()
        ));
    }
    let mut out: Vec<u8> = Vec::with_capacity(out_len);
    let mut ip = 0usize;
    let next = |ip: &mut usize| -> Result<usize, String> {
        let b = *input
            .get(*ip)
            .ok_or_else(|| format!("LZF: stream ends inside a back-reference at byte {ip}"))?;
        *ip += 1;
        Ok(usize::from(b))
    };
    while ip < input.len() {
        let ctrl = next(&mut ip)?;
        if ctrl < 32 {
            // Literal run of ctrl + 1 bytes.
            let len = ctrl + 1;
            let literal = input.get(ip..ip + len).ok_or_else(|| {
                format!(
                    "LZF: literal run at byte {} runs past the end of the stream",
                    ip - 1
                )
            })?;
            check_room(&out, len, out_len, ip - 1)?;
            out.extend_from_slice(literal);
            ip += len;
        } else {
            // Back-reference: length in the top 3 bits (7 = one more length byte), distance in 13 bits.
            let at = ip - 1;
            let mut len = ctrl >> 5;
            if len == 7 {
                len += next(&mut ip)?;
            }
            len += 2;
            let distance = ((ctrl & 0x1f) << 8) + next(&mut ip)? + 1;
            if distance > out.len() {
                return Err(format!(
                    "LZF: back-reference at byte {at} points {distance} bytes back, before the start of the output"
                ));
            }
            check_room(&out, len, out_len, at)?;
            let start = out.len() - distance;
            if distance >= len {
                out.extend_from_within(start..start + len);
            } else {
                // Overlapping copy repeats the last `distance` bytes (run-length coding).
                for k in 0..len {
                    let b = out[start + k];
                    out.push(b);
                }
            }
        }
    }
    if out.len() != out_len {
        return Err(format!(
            "LZF: stream expands to {} bytes, the header declares {out_len}",
            out.len()
        ));
    }
    Ok(out)
}

fn check_room(out: &[u8], len: usize, out_len: usize, at: usize) -> Result<(), String> {
    if out.len() + len > out_len {
        return Err(format!(
            "LZF: data at byte {at} expands past the declared {out_len} bytes"
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn literals_and_back_references() {
        // "abc" literal, then a back-reference of length 6 at distance 3: "abcabcabc".
        let stream = [2, b'a', b'b', b'c', (4 << 5), 2];
        assert_eq!(decompress(&stream, 9).unwrap(), b"abcabcabc");
        // Long back-reference (length byte): 1 literal 'x' then 7+3+2 = 12 copies.
        let stream = [0, b'x', (7 << 5), 3, 0];
        assert_eq!(decompress(&stream, 13).unwrap(), vec![b'x'; 13]);
    }

    #[test]
    fn corrupt_streams_are_errors() {
        assert!(decompress(&[5, b'a'], 6)
            .unwrap_err()
            .contains("past the end"));
        assert!(decompress(&[0, b'a', (1 << 5), 5], 4)
            .unwrap_err()
            .contains("before the start"));
        assert!(decompress(&[2, b'a', b'b', b'c'], 2)
            .unwrap_err()
            .contains("past the declared"));
        assert!(decompress(&[2, b'a', b'b', b'c'], 4)
            .unwrap_err()
            .contains("declares 4"));
        assert!(decompress(&[0, b'a', (1 << 5)], 4)
            .unwrap_err()
            .contains("ends inside"));
        assert!(decompress(&[1, 2, 3], 1 << 40)
            .unwrap_err()
            .contains("cannot expand"));
    }
}

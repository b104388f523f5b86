//! NumPy `.npy` (format 1.0) for the arrays `m2v embed` writes: 2-D `float32` and
//! 1-D `int64`, little-endian, C order. Sans-io: bytes in, bytes out.

/// An `.npy` file that is not one of the arrays this module reads.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{detail}")]
pub struct NpyError {
    /// What is wrong (magic, version, header, dtype, shape or size).
    pub detail: String,
}

fn bad(detail: String) -> NpyError {
    NpyError { detail }
}

/// An `.npy` file of a `rows x cols` `float32` array.
pub fn encode_f32(rows: usize, cols: usize, data: &[f32]) -> Vec<u8> {
    let mut out = header("<f4", &format!("({rows}, {cols})"));
    out.extend(data.iter().flat_map(|x| x.to_le_bytes()));
    out
}

/// An `.npy` file of a 1-D `int64` array.
pub fn encode_i64(data: &[i64]) -> Vec<u8> {
    let mut out = header("<i8", &format!("({},)", data.len()));
    out.extend(data.iter().flat_map(|x| x.to_le_bytes()));
    out
}

fn header(descr: &str, shape: &str) -> Vec<u8> {
    let dict = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
    // magic (6) + version (2) + length (2) + dict + padding + '\n' to a multiple of 64
    let total = (10 + dict.len() + 1).div_ceil(64) * 64;
    let pad = total - 10 - dict.len() - 1;
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&((total - 10) as u16).to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    out.extend(std::iter::repeat_n(b' ', pad));
    out.push(b'\n');
    out
}

/// Reads a 2-D `float32` `.npy` written by [`encode_f32`] (or NumPy): (rows, cols, data).
pub fn decode_f32(bytes: &[u8]) -> Result<(usize, usize, Vec<f32>), NpyError> {
    let (dict, body) = split(bytes)?;
    if !dict.contains("'descr': '<f4'") || !dict.contains("'fortran_order': False") {
        return Err(bad(format!(
            "not a C-order little-endian float32 array: {dict}"
        )));
    }
    let shape = shape_of(&dict)?;
    let [rows, cols] = shape[..] else {
        return Err(bad(format!("expected a 2-D array, shape {shape:?}")));
    };
    if body.len() != rows * cols * 4 {
        return Err(bad(format!(
            "{} data bytes for shape ({rows}, {cols})",
            body.len()
        )));
    }
    let data = body
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    Ok((rows, cols, data))
}

/// Reads a 1-D `int64` `.npy`.
pub fn decode_i64(bytes: &[u8]) -> Result<Vec<i64>, NpyError> {
    let (dict, body) = split(bytes)?;
    if !dict.contains("'descr': '<i8'") {
        return Err(bad(format!("not a little-endian int64 array: {dict}")));
    }
    let shape = shape_of(&dict)?;
    if shape.len() != 1 || body.len() != shape[0] * 8 {
        return Err(bad(format!(
            "expected a 1-D array of {} bytes, shape {shape:?}",
            body.len()
        )));
    }
    Ok(body
        .chunks_exact(8)
        .map(|c| i64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
        .collect())
}

fn split(bytes: &[u8]) -> Result<(String, &[u8]), NpyError> {
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(bad("not an .npy file (bad magic)".into()));
    }
    let (len, start) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 if bytes.len() >= 12 => (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        ),
        v => return Err(bad(format!("unsupported .npy version {v}"))),
    };
    let dict = bytes
        .get(start..start + len)
        .ok_or_else(|| bad("header cut short".into()))?;
    let dict = String::from_utf8_lossy(dict).into_owned();
    Ok((dict, &bytes[start + len..]))
}

fn shape_of(dict: &str) -> Result<Vec<usize>, NpyError> {
    let s = dict
        .split("'shape':")
        .nth(1)
        .and_then(|r| r.split_once('('))
        .and_then(|(_, r)| r.split_once(')'))
        .map(|(inner, _)| inner)
        .ok_or_else(|| bad(format!("no shape in {dict}")))?;
    s.split(',')
        .map(str::trim)
        .filter(|x| !x.is_empty())
        .map(|x| {
            x.parse::<usize>()
                .map_err(|_| bad(format!("bad shape {s:?}")))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_and_aligns_the_header() {
        let b = encode_f32(2, 3, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.5]);
        assert_eq!((b.len() - 24) % 64, 0);
        assert_eq!(
            decode_f32(&b),
            Ok((2, 3, vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.5]))
        );
        let b = encode_i64(&[0, 10, -3]);
        assert_eq!(decode_i64(&b), Ok(vec![0, 10, -3]));
        assert!(decode_f32(b"nope").is_err());
        assert!(decode_f32(&encode_i64(&[1])).is_err());
    }
}

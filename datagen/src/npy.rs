//! The NumPy `.npy` format (version 1.0), written and read without numpy.
//!
//! A file is: the magic `\x93NUMPY`, the version bytes `1, 0`, a little-endian `u16` header
//! length, then an ASCII Python dict literal
//! `{'descr': '<i4', 'fortran_order': False, 'shape': (N, 2), }` padded with spaces and ended by
//! `\n` so that the data starts at a multiple of 64 bytes, then the raw C-order array data.
//! Only the little-endian element types used by the datasets are supported.

use crate::error::DataError;

/// Element types of the arrays we write.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dtype {
    U8,
    I32,
    U64,
    F32,
    F64,
}

impl Dtype {
    /// The numpy type string.
    pub fn descr(self) -> &'static str {
        match self {
            Dtype::U8 => "|u1",
            Dtype::I32 => "<i4",
            Dtype::U64 => "<u8",
            Dtype::F32 => "<f4",
            Dtype::F64 => "<f8",
        }
    }

    pub fn size(self) -> usize {
        match self {
            Dtype::U8 => 1,
            Dtype::I32 | Dtype::F32 => 4,
            Dtype::U64 | Dtype::F64 => 8,
        }
    }

    fn from_descr(s: &str) -> Option<Self> {
        Some(match s {
            "|u1" | "<u1" => Dtype::U8,
            "<i4" => Dtype::I32,
            "<u8" => Dtype::U64,
            "<f4" => Dtype::F32,
            "<f8" => Dtype::F64,
            _ => return None,
        })
    }
}

/// An n-dimensional array in C order with its raw little-endian bytes.
#[derive(Clone, Debug, PartialEq)]
pub struct Array {
    pub dtype: Dtype,
    pub shape: Vec<usize>,
    pub data: Vec<u8>,
}

impl Array {
    fn checked(dtype: Dtype, shape: Vec<usize>, data: Vec<u8>) -> Self {
        let n: usize = shape.iter().product();
        assert_eq!(
            n * dtype.size(),
            data.len(),
            "array data does not match its shape {shape:?}"
        );
        Self { dtype, shape, data }
    }

    pub fn from_u8(shape: Vec<usize>, v: Vec<u8>) -> Self {
        Self::checked(Dtype::U8, shape, v)
    }

    pub fn from_i32(shape: Vec<usize>, v: &[i32]) -> Self {
        Self::from_elements(shape, v)
    }

    pub fn from_u64(shape: Vec<usize>, v: &[u64]) -> Self {
        Self::from_elements(shape, v)
    }

    pub fn from_f32(shape: Vec<usize>, v: &[f32]) -> Self {
        Self::from_elements(shape, v)
    }

    pub fn from_f64(shape: Vec<usize>, v: &[f64]) -> Self {
        Self::from_elements(shape, v)
    }

    fn from_elements<T: Element>(shape: Vec<usize>, v: &[T]) -> Self {
        let mut data = Vec::with_capacity(v.len() * T::DTYPE.size());
        for &x in v {
            x.put(&mut data);
        }
        Self::checked(T::DTYPE, shape, data)
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        self.shape.iter().product()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn expect(&self, dtype: Dtype) -> Result<(), DataError> {
        if self.dtype != dtype {
            return Err(DataError::Npy(format!(
                "array is {:?}, not {:?}",
                self.dtype, dtype
            )));
        }
        Ok(())
    }

    pub fn to_u8(&self) -> Result<Vec<u8>, DataError> {
        self.expect(Dtype::U8)?;
        Ok(self.data.clone())
    }

    pub fn to_i32(&self) -> Result<Vec<i32>, DataError> {
        self.elements()
    }

    pub fn to_u64(&self) -> Result<Vec<u64>, DataError> {
        self.elements()
    }

    pub fn to_f32(&self) -> Result<Vec<f32>, DataError> {
        self.elements()
    }

    pub fn to_f64(&self) -> Result<Vec<f64>, DataError> {
        self.elements()
    }

    fn elements<T: Element>(&self) -> Result<Vec<T>, DataError> {
        self.expect(T::DTYPE)?;
        Ok(self
            .data
            .chunks_exact(T::DTYPE.size())
            .map(T::get)
            .collect())
    }
}

/// A multi-byte element type of the arrays, stored little-endian.
trait Element: Copy {
    const DTYPE: Dtype;
    /// Appends the element's little-endian bytes.
    fn put(self, out: &mut Vec<u8>);
    /// Reads an element from exactly its size of little-endian bytes.
    fn get(bytes: &[u8]) -> Self;
}

macro_rules! element {
    ($($t:ty => $dtype:expr),*) => {$(
        impl Element for $t {
            const DTYPE: Dtype = $dtype;
            fn put(self, out: &mut Vec<u8>) {
                out.extend_from_slice(&self.to_le_bytes());
            }
            fn get(bytes: &[u8]) -> Self {
                <$t>::from_le_bytes(bytes.try_into().unwrap())
            }
        }
    )*};
}

element!(i32 => Dtype::I32, u64 => Dtype::U64, f32 => Dtype::F32, f64 => Dtype::F64);

const MAGIC: &[u8; 6] = b"\x93NUMPY";

/// The header (magic, version, length, dict, padding) of an array.
pub fn header(dtype: Dtype, shape: &[usize]) -> Vec<u8> {
    let shape_s = match shape.len() {
        0 => "()".to_string(),
        1 => format!("({},)", shape[0]),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let mut dict = format!(
        "{{'descr': '{}', 'fortran_order': False, 'shape': {}, }}",
        dtype.descr(),
        shape_s
    );
    // magic(6) + version(2) + len(2) + dict + '\n' must be a multiple of 64.
    let unpadded = 10 + dict.len() + 1;
    let pad = (64 - unpadded % 64) % 64;
    dict.extend(std::iter::repeat_n(' ', pad));
    dict.push('\n');
    let mut out = Vec::with_capacity(10 + dict.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&[1, 0]);
    out.extend_from_slice(&(dict.len() as u16).to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    out
}

/// The complete `.npy` bytes of an array.
pub fn encode(a: &Array) -> Vec<u8> {
    let mut out = header(a.dtype, &a.shape);
    out.extend_from_slice(&a.data);
    out
}

/// Parses `.npy` bytes (version 1.0 or 2.0, C order, the dtypes of [`Dtype`]).
pub fn decode(bytes: &[u8]) -> Result<Array, DataError> {
    let bad = |m: &str| DataError::Npy(m.to_string());
    if bytes.len() < 10 || &bytes[..6] != MAGIC {
        return Err(bad("missing \\x93NUMPY magic"));
    }
    let (hlen, start) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 => {
            if bytes.len() < 12 {
                return Err(bad("truncated header"));
            }
            (
                u32::from_le_bytes(bytes[8..12].try_into().unwrap()) as usize,
                12,
            )
        }
        v => return Err(DataError::Npy(format!("unsupported .npy version {v}"))),
    };
    let end = start + hlen;
    if bytes.len() < end {
        return Err(bad("truncated header"));
    }
    let dict = std::str::from_utf8(&bytes[start..end]).map_err(|_| bad("header is not ASCII"))?;
    if !dict.ends_with('\n') {
        return Err(bad("header does not end with a newline"));
    }
    let field = |key: &str| -> Result<&str, DataError> {
        let k = format!("'{key}':");
        let i = dict
            .find(&k)
            .ok_or_else(|| DataError::Npy(format!("header lacks '{key}'")))?;
        Ok(dict[i + k.len()..].trim_start())
    };
    let descr_s = field("descr")?;
    let descr = descr_s
        .strip_prefix('\'')
        .and_then(|s| s.split('\'').next())
        .ok_or_else(|| bad("bad descr"))?;
    let dtype = Dtype::from_descr(descr)
        .ok_or_else(|| DataError::Npy(format!("unsupported dtype {descr}")))?;
    if !field("fortran_order")?.starts_with("False") {
        return Err(bad("fortran_order arrays are not supported"));
    }
    let shape_s = field("shape")?;
    let shape_s = shape_s
        .strip_prefix('(')
        .and_then(|s| s.split(')').next())
        .ok_or_else(|| bad("bad shape"))?;
    let mut shape = Vec::new();
    for part in shape_s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        shape.push(
            part.parse::<usize>()
                .map_err(|_| DataError::Npy(format!("bad shape entry {part:?}")))?,
        );
    }
    let n: usize = shape.iter().product();
    let data = &bytes[end..];
    if data.len() != n * dtype.size() {
        return Err(DataError::Npy(format!(
            "data has {} bytes, shape {:?} of {} needs {}",
            data.len(),
            shape,
            descr,
            n * dtype.size()
        )));
    }
    Ok(Array {
        dtype,
        shape,
        data: data.to_vec(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_is_aligned_and_exact() {
        let h = header(Dtype::I32, &[3, 2]);
        assert_eq!(h.len() % 64, 0);
        let dict = std::str::from_utf8(&h[10..]).unwrap();
        assert!(dict.starts_with("{'descr': '<i4', 'fortran_order': False, 'shape': (3, 2), }"));
        assert!(dict.ends_with(" \n"));
        assert_eq!(u16::from_le_bytes([h[8], h[9]]) as usize, h.len() - 10);
        let h1 = header(Dtype::F64, &[5]);
        assert!(
            std::str::from_utf8(&h1[10..])
                .unwrap()
                .contains("'shape': (5,), }")
        );
    }

    #[test]
    fn round_trip() {
        let a = Array::from_f64(vec![2, 2], &[1.0, -2.5, 3.25, f64::MAX]);
        let b = decode(&encode(&a)).unwrap();
        assert_eq!(a, b);
        assert_eq!(b.to_f64().unwrap(), vec![1.0, -2.5, 3.25, f64::MAX]);
        let e = Array::from_i32(vec![0, 2], &[]);
        assert_eq!(decode(&encode(&e)).unwrap(), e);
    }

    #[test]
    fn rejects_bad_input() {
        assert!(matches!(decode(b"nope"), Err(DataError::Npy(_))));
        let mut bytes = encode(&Array::from_u8(vec![4], vec![1, 2, 3, 4]));
        bytes.pop();
        let err = decode(&bytes).unwrap_err().to_string();
        assert!(err.contains("data has 3 bytes"), "{err}");
        let a = Array::from_u8(vec![1], vec![1]);
        assert!(a.to_f64().is_err());
    }
}

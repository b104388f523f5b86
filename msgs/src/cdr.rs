//! Little-endian CDR (XCDR1 "plain CDR") as ROS 2 puts it on the wire and in bags.
//!
//! A serde [`Serializer`] and [`Deserializer`] over byte slices: no I/O, so they are
//! easy to fuzz. Alignment is relative to the first byte after the 4-byte
//! encapsulation header `00 01 00 00`, primitives are aligned to their size
//! (8 at most), strings are a `u32` length that counts a trailing NUL, and
//! sequences (and `serde_bytes` byte buffers) are a `u32` element count followed
//! by the elements. Fixed-size arrays (`[f64; 9]`) are serde tuples: no length.
//!
//! Decoding never panics on malformed input: every failure is a [`CdrError`]
//! with the byte offset (counted from the start of the payload, header
//! included) where it was detected.

use serde::de::{self, DeserializeSeed, SeqAccess, Visitor};
use serde::ser::{self, Serialize};
use std::fmt;

/// The encapsulation header of little-endian plain CDR (`CDR_LE`, options 0).
pub const ENCAPSULATION_CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];
/// Length of the encapsulation header.
pub const HEADER_LEN: usize = 4;

/// A CDR encoding or decoding failure, before it is attributed to a message type.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum CdrError {
    /// The payload is shorter than the encapsulation header.
    #[error("payload of {len} bytes is shorter than the 4-byte CDR encapsulation header")]
    MissingHeader {
        /// Payload length in bytes.
        len: usize,
    },
    /// The encapsulation header is not little-endian plain CDR.
    #[error(
        "unsupported CDR encapsulation header {got:02x?} at offset 0 (expected 00 01 00 00, little-endian plain CDR)"
    )]
    Encapsulation {
        /// The four header bytes found.
        got: [u8; 4],
    },
    /// The payload ended before a value was complete.
    #[error("truncated at byte offset {offset}: {what} needs {needed} bytes, {available} left")]
    Truncated {
        /// Byte offset from the start of the payload.
        offset: usize,
        /// What was being read.
        what: &'static str,
        /// Bytes needed.
        needed: usize,
        /// Bytes left in the payload.
        available: usize,
    },
    /// A value was read but is not valid for its field.
    #[error("invalid {what} at byte offset {offset}: {detail}")]
    Invalid {
        /// Byte offset from the start of the payload.
        offset: usize,
        /// What was being read.
        what: &'static str,
        /// Why it is invalid.
        detail: String,
    },
    /// A value cannot be represented in CDR (for example a map or an `Option`).
    #[error("cannot encode: {0}")]
    Unsupported(String),
    /// A serde error raised by a type's own (de)serialisation code.
    #[error("{message} (at byte offset {offset})")]
    Custom {
        /// Byte offset from the start of the payload (0 when encoding).
        offset: usize,
        /// serde's message.
        message: String,
    },
}

/// Internal error: a [`CdrError`] whose offset is filled in by the caller when unknown.
#[derive(Debug)]
pub struct Error(CdrError);

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.fmt(f)
    }
}
impl std::error::Error for Error {}
impl ser::Error for Error {
    fn custom<T: fmt::Display>(msg: T) -> Self {
        Error(CdrError::Custom {
            offset: 0,
            message: msg.to_string(),
        })
    }
}
impl de::Error for Error {
    fn custom<T: fmt::Display>(msg: T) -> Self {
        Error(CdrError::Custom {
            offset: usize::MAX,
            message: msg.to_string(),
        })
    }
}

/// Serialises `value` as a complete CDR payload: encapsulation header, then the body.
pub fn to_vec<T: Serialize + ?Sized>(value: &T) -> Result<Vec<u8>, CdrError> {
    let mut buf = Vec::with_capacity(64);
    to_writer(value, &mut buf)?;
    Ok(buf)
}

/// Appends the CDR payload of `value` (header included) to `buf`, reusing its allocation.
pub fn to_writer<T: Serialize + ?Sized>(value: &T, buf: &mut Vec<u8>) -> Result<(), CdrError> {
    let start = buf.len();
    buf.extend_from_slice(&ENCAPSULATION_CDR_LE);
    let mut ser = Serializer {
        buf,
        origin: start + HEADER_LEN,
    };
    value.serialize(&mut ser).map_err(|e| e.0)
}

/// Decodes a complete CDR payload (header included). Trailing bytes after the
/// value (alignment padding some writers add) are ignored.
pub fn from_slice<'de, T: serde::Deserialize<'de>>(payload: &'de [u8]) -> Result<T, CdrError> {
    let header = payload
        .get(..HEADER_LEN)
        .ok_or(CdrError::MissingHeader { len: payload.len() })?;
    // Byte 0 is reserved (0), byte 1 the representation: 0x01 = CDR_LE.
    if header[0] != 0x00 || header[1] != 0x01 {
        let mut got = [0u8; 4];
        got.copy_from_slice(header);
        return Err(CdrError::Encapsulation { got });
    }
    let mut de = Deserializer {
        input: payload,
        pos: HEADER_LEN,
    };
    T::deserialize(&mut de).map_err(|Error(e)| match e {
        CdrError::Custom {
            offset: usize::MAX,
            message,
        } => CdrError::Custom {
            offset: de.pos,
            message,
        },
        other => other,
    })
}

struct Serializer<'a> {
    buf: &'a mut Vec<u8>,
    origin: usize,
}

impl Serializer<'_> {
    fn align(&mut self, n: usize) {
        let rel = self.buf.len() - self.origin;
        let pad = (n - rel % n) % n;
        self.buf.resize(self.buf.len() + pad, 0);
    }
    fn len_u32(len: usize, what: &str) -> Result<u32, Error> {
        u32::try_from(len).map_err(|_| {
            Error(CdrError::Unsupported(format!(
                "{what} of length {len} exceeds u32::MAX"
            )))
        })
    }
    fn unsupported<T>(what: &str) -> Result<T, Error> {
        Err(Error(CdrError::Unsupported(format!(
            "{what} has no CDR representation in ROS 2"
        ))))
    }
}

macro_rules! ser_prim {
    ($fn:ident, $t:ty) => {
        fn $fn(self, v: $t) -> Result<(), Error> {
            self.align(std::mem::size_of::<$t>());
            self.buf.extend_from_slice(&v.to_le_bytes());
            Ok(())
        }
    };
}

impl ser::Serializer for &mut Serializer<'_> {
    type Ok = ();
    type Error = Error;
    type SerializeSeq = Self;
    type SerializeTuple = Self;
    type SerializeTupleStruct = Self;
    type SerializeTupleVariant = Self;
    type SerializeMap = ser::Impossible<(), Error>;
    type SerializeStruct = Self;
    type SerializeStructVariant = Self;

    fn serialize_bool(self, v: bool) -> Result<(), Error> {
        self.buf.push(u8::from(v));
        Ok(())
    }
    ser_prim!(serialize_i8, i8);
    ser_prim!(serialize_u8, u8);
    ser_prim!(serialize_i16, i16);
    ser_prim!(serialize_u16, u16);
    ser_prim!(serialize_i32, i32);
    ser_prim!(serialize_u32, u32);
    ser_prim!(serialize_i64, i64);
    ser_prim!(serialize_u64, u64);
    ser_prim!(serialize_f32, f32);
    ser_prim!(serialize_f64, f64);

    fn serialize_char(self, _v: char) -> Result<(), Error> {
        Serializer::unsupported("a Rust char (use u8)")
    }
    fn serialize_str(self, v: &str) -> Result<(), Error> {
        let n = Serializer::len_u32(v.len() + 1, "string")?;
        self.serialize_u32(n)?;
        self.buf.extend_from_slice(v.as_bytes());
        self.buf.push(0);
        Ok(())
    }
    fn serialize_bytes(self, v: &[u8]) -> Result<(), Error> {
        let n = Serializer::len_u32(v.len(), "byte sequence")?;
        self.serialize_u32(n)?;
        self.buf.extend_from_slice(v);
        Ok(())
    }
    fn serialize_none(self) -> Result<(), Error> {
        Serializer::unsupported("an Option")
    }
    fn serialize_some<T: Serialize + ?Sized>(self, _v: &T) -> Result<(), Error> {
        Serializer::unsupported("an Option")
    }
    fn serialize_unit(self) -> Result<(), Error> {
        Ok(())
    }
    fn serialize_unit_struct(self, _name: &'static str) -> Result<(), Error> {
        Ok(())
    }
    fn serialize_unit_variant(
        self,
        _n: &'static str,
        idx: u32,
        _v: &'static str,
    ) -> Result<(), Error> {
        self.serialize_u32(idx)
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(
        self,
        _n: &'static str,
        v: &T,
    ) -> Result<(), Error> {
        v.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _n: &'static str,
        idx: u32,
        _v: &'static str,
        value: &T,
    ) -> Result<(), Error> {
        self.serialize_u32(idx)?;
        value.serialize(self)
    }
    fn serialize_seq(self, len: Option<usize>) -> Result<Self, Error> {
        let Some(len) = len else {
            return Serializer::unsupported("a sequence of unknown length");
        };
        let n = Serializer::len_u32(len, "sequence")?;
        self.serialize_u32(n)?;
        Ok(self)
    }
    fn serialize_tuple(self, _len: usize) -> Result<Self, Error> {
        Ok(self)
    }
    fn serialize_tuple_struct(self, _n: &'static str, _len: usize) -> Result<Self, Error> {
        Ok(self)
    }
    fn serialize_tuple_variant(
        self,
        _n: &'static str,
        idx: u32,
        _v: &'static str,
        _len: usize,
    ) -> Result<Self, Error> {
        self.serialize_u32(idx)?;
        Ok(self)
    }
    fn serialize_map(self, _len: Option<usize>) -> Result<Self::SerializeMap, Error> {
        Serializer::unsupported("a map")
    }
    fn serialize_struct(self, _n: &'static str, _len: usize) -> Result<Self, Error> {
        Ok(self)
    }
    fn serialize_struct_variant(
        self,
        _n: &'static str,
        idx: u32,
        _v: &'static str,
        _len: usize,
    ) -> Result<Self, Error> {
        self.serialize_u32(idx)?;
        Ok(self)
    }
}

macro_rules! ser_compound {
    ($trait:ident, $fn:ident) => {
        impl ser::$trait for &mut Serializer<'_> {
            type Ok = ();
            type Error = Error;
            fn $fn<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Error> {
                v.serialize(&mut **self)
            }
            fn end(self) -> Result<(), Error> {
                Ok(())
            }
        }
    };
}
ser_compound!(SerializeSeq, serialize_element);
ser_compound!(SerializeTuple, serialize_element);
ser_compound!(SerializeTupleStruct, serialize_field);
ser_compound!(SerializeTupleVariant, serialize_field);

impl ser::SerializeStruct for &mut Serializer<'_> {
    type Ok = ();
    type Error = Error;
    fn serialize_field<T: Serialize + ?Sized>(
        &mut self,
        _k: &'static str,
        v: &T,
    ) -> Result<(), Error> {
        v.serialize(&mut **self)
    }
    fn end(self) -> Result<(), Error> {
        Ok(())
    }
}
impl ser::SerializeStructVariant for &mut Serializer<'_> {
    type Ok = ();
    type Error = Error;
    fn serialize_field<T: Serialize + ?Sized>(
        &mut self,
        _k: &'static str,
        v: &T,
    ) -> Result<(), Error> {
        v.serialize(&mut **self)
    }
    fn end(self) -> Result<(), Error> {
        Ok(())
    }
}

struct Deserializer<'de> {
    input: &'de [u8],
    pos: usize,
}

impl<'de> Deserializer<'de> {
    fn align(&mut self, n: usize, what: &'static str) -> Result<(), Error> {
        let rel = self.pos - HEADER_LEN;
        let pad = (n - rel % n) % n;
        self.take(pad, what).map(|_| ())
    }
    fn take(&mut self, n: usize, what: &'static str) -> Result<&'de [u8], Error> {
        let available = self.input.len() - self.pos;
        if n > available {
            return Err(Error(CdrError::Truncated {
                offset: self.pos,
                what,
                needed: n,
                available,
            }));
        }
        let s = &self.input[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
    fn prim<const N: usize>(&mut self, what: &'static str) -> Result<[u8; N], Error> {
        if N > 1 {
            self.align(N, what)?;
        }
        let s = self.take(N, what)?;
        let mut a = [0u8; N];
        a.copy_from_slice(s);
        Ok(a)
    }
    fn read_u32(&mut self, what: &'static str) -> Result<u32, Error> {
        Ok(u32::from_le_bytes(self.prim::<4>(what)?))
    }
    fn invalid(&self, offset: usize, what: &'static str, detail: String) -> Error {
        Error(CdrError::Invalid {
            offset,
            what,
            detail,
        })
    }
    fn read_str(&mut self) -> Result<&'de str, Error> {
        let len = self.read_u32("string length")? as usize;
        let start = self.pos;
        if len == 0 {
            // Some writers encode "" as length 0 without the NUL.
            return Ok("");
        }
        let bytes = self.take(len, "string")?;
        let (body, nul) = bytes.split_at(len - 1);
        if nul != [0] {
            return Err(self.invalid(
                start + len - 1,
                "string",
                format!("expected the terminating NUL, found 0x{:02x}", nul[0]),
            ));
        }
        std::str::from_utf8(body)
            .map_err(|e| self.invalid(start + e.valid_up_to(), "string", format!("not UTF-8: {e}")))
    }
    fn read_count(&mut self, what: &'static str) -> Result<usize, Error> {
        let at = self.pos;
        let n = self.read_u32(what)? as usize;
        // Every ROS 2 element takes at least one byte: a count beyond the rest of
        // the payload means it was cut short (or is corrupt), and must not drive
        // an allocation.
        let available = self.input.len() - self.pos;
        if n > available {
            return Err(Error(CdrError::Truncated {
                offset: at,
                what,
                needed: n,
                available,
            }));
        }
        Ok(n)
    }
    fn unsupported<T>(&self, what: &str) -> Result<T, Error> {
        Err(Error(CdrError::Invalid {
            offset: self.pos,
            what: "type",
            detail: format!("{what} cannot be decoded from CDR (not self-describing)"),
        }))
    }
}

macro_rules! de_prim {
    ($fn:ident, $visit:ident, $t:ty, $what:literal) => {
        fn $fn<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Error> {
            const N: usize = std::mem::size_of::<$t>();
            visitor.$visit(<$t>::from_le_bytes(self.prim::<N>($what)?))
        }
    };
}

impl<'de> de::Deserializer<'de> for &mut Deserializer<'de> {
    type Error = Error;

    fn deserialize_any<V: Visitor<'de>>(self, _visitor: V) -> Result<V::Value, Error> {
        self.unsupported("a value of unknown type")
    }
    fn deserialize_bool<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Error> {
        let at = self.pos;
        match self.prim::<1>("bool")?[0] {
            0 => visitor.visit_bool(false),
            1 => visitor.visit_bool(true),
            b => Err(self.invalid(at, "bool", format!("expected 0 or 1, found {b}"))),
        }
    }
    de_prim!(deserialize_i8, visit_i8, i8, "int8");
    de_prim!(deserialize_u8, visit_u8, u8, "uint8");
    de_prim!(deserialize_i16, visit_i16, i16, "int16");
    de_prim!(deserialize_u16, visit_u16, u16, "uint16");
    de_prim!(deserialize_i32, visit_i32, i32, "int32");
    de_prim!(deserialize_u32, visit_u32, u32, "uint32");
    de_prim!(deserialize_i64, visit_i64, i64, "int64");
    de_prim!(deserialize_u64, visit_u64, u64, "uint64");
    de_prim!(deserialize_f32, visit_f32, f32, "float32");
    de_prim!(deserialize_f64, visit_f64, f64, "float64");

    fn deserialize_char<V: Visitor<'de>>(self, _visitor: V) -> Result<V::Value, Error> {
        self.unsupported("a Rust char")
    }
    fn deserialize_str<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Error> {
        visitor.visit_borrowed_str(self.read_str()?)
    }
    fn deserialize_string<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Error> {
        self.deserialize_str(visitor)
    }
    fn deserialize_bytes<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Error> {
        let n = self.read_count("byte sequence")?;
        visitor.visit_borrowed_bytes(self.take(n, "byte sequence")?)
    }
    fn deserialize_byte_buf<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Error> {
        self.deserialize_bytes(visitor)
    }
    fn deserialize_option<V: Visitor<'de>>(self, _visitor: V) -> Result<V::Value, Error> {
        self.unsupported("an Option")
    }
    fn deserialize_unit<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Error> {
        visitor.visit_unit()
    }
    fn deserialize_unit_struct<V: Visitor<'de>>(
        self,
        _n: &'static str,
        visitor: V,
    ) -> Result<V::Value, Error> {
        visitor.visit_unit()
    }
    fn deserialize_newtype_struct<V: Visitor<'de>>(
        self,
        _n: &'static str,
        visitor: V,
    ) -> Result<V::Value, Error> {
        visitor.visit_newtype_struct(self)
    }
    fn deserialize_seq<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Error> {
        let n = self.read_count("sequence")?;
        visitor.visit_seq(Counted { de: self, left: n })
    }
    fn deserialize_tuple<V: Visitor<'de>>(self, len: usize, visitor: V) -> Result<V::Value, Error> {
        visitor.visit_seq(Counted {
            de: self,
            left: len,
        })
    }
    fn deserialize_tuple_struct<V: Visitor<'de>>(
        self,
        _n: &'static str,
        len: usize,
        visitor: V,
    ) -> Result<V::Value, Error> {
        self.deserialize_tuple(len, visitor)
    }
    fn deserialize_map<V: Visitor<'de>>(self, _visitor: V) -> Result<V::Value, Error> {
        self.unsupported("a map")
    }
    fn deserialize_struct<V: Visitor<'de>>(
        self,
        _n: &'static str,
        fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, Error> {
        self.deserialize_tuple(fields.len(), visitor)
    }
    fn deserialize_enum<V: Visitor<'de>>(
        self,
        _n: &'static str,
        _variants: &'static [&'static str],
        _visitor: V,
    ) -> Result<V::Value, Error> {
        self.unsupported("an enum")
    }
    fn deserialize_identifier<V: Visitor<'de>>(self, _visitor: V) -> Result<V::Value, Error> {
        self.unsupported("an identifier")
    }
    fn deserialize_ignored_any<V: Visitor<'de>>(self, _visitor: V) -> Result<V::Value, Error> {
        self.unsupported("an ignored value")
    }
    fn is_human_readable(&self) -> bool {
        false
    }
}

struct Counted<'a, 'de> {
    de: &'a mut Deserializer<'de>,
    left: usize,
}

impl<'de> SeqAccess<'de> for Counted<'_, 'de> {
    type Error = Error;
    fn next_element_seed<T: DeserializeSeed<'de>>(
        &mut self,
        seed: T,
    ) -> Result<Option<T::Value>, Error> {
        if self.left == 0 {
            return Ok(None);
        }
        self.left -= 1;
        seed.deserialize(&mut *self.de).map(Some)
    }
    fn size_hint(&self) -> Option<usize> {
        Some(self.left)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::{Deserialize, Serialize};

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    struct Mixed {
        a: u8,
        b: f64,
        s: String,
        v: Vec<u16>,
        arr: [f32; 2],
        flag: bool,
    }

    #[test]
    fn alignment_is_relative_to_the_body() {
        let m = Mixed {
            a: 7,
            b: 1.5,
            s: "hi".into(),
            v: vec![1, 2],
            arr: [0.5, 2.0],
            flag: true,
        };
        let bytes = to_vec(&m).unwrap();
        // header, a, 7 pad bytes, then the f64 at body offset 8.
        assert_eq!(&bytes[..5], &[0, 1, 0, 0, 7]);
        assert_eq!(&bytes[5..12], &[0; 7]);
        assert_eq!(&bytes[12..20], &1.5f64.to_le_bytes());
        // string: length 3 (with NUL), 'h', 'i', 0
        assert_eq!(&bytes[20..27], &[3, 0, 0, 0, b'h', b'i', 0]);
        let back: Mixed = from_slice(&bytes).unwrap();
        assert_eq!(back, m);
    }

    #[test]
    fn truncation_names_the_offset() {
        let m = Mixed {
            a: 1,
            b: 2.0,
            s: "abc".into(),
            v: vec![],
            arr: [0.0; 2],
            flag: false,
        };
        let bytes = to_vec(&m).unwrap();
        let err = from_slice::<Mixed>(&bytes[..15]).unwrap_err();
        assert_eq!(
            err,
            CdrError::Truncated {
                offset: 12,
                what: "float64",
                needed: 8,
                available: 3
            }
        );
        assert!(err.to_string().contains("offset 12"), "{err}");
    }

    #[test]
    fn big_endian_and_short_headers_are_rejected() {
        assert_eq!(
            from_slice::<u32>(&[0, 1]),
            Err(CdrError::MissingHeader { len: 2 })
        );
        assert!(matches!(
            from_slice::<u32>(&[0, 0, 0, 0, 1, 0, 0, 0]),
            Err(CdrError::Encapsulation { got: [0, 0, 0, 0] })
        ));
    }

    #[test]
    fn huge_sequence_counts_do_not_allocate() {
        let bytes = [0, 1, 0, 0, 0xff, 0xff, 0xff, 0xff];
        let err = from_slice::<Vec<u8>>(&bytes).unwrap_err();
        assert!(
            matches!(
                err,
                CdrError::Truncated {
                    offset: 4,
                    needed: 0xffff_ffff,
                    ..
                }
            ),
            "{err}"
        );
    }
}

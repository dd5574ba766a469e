//! The numbers of a VTK data array: its scalar type and byte order, and their conversion
//! to the types the core's mesh inputs use (f32 or f64 coordinates and fields, u32 or i64
//! cell vertex indices, i64 offsets, u8 cell types).
//!
//! An array whose file type is already the target type (Float32 or Float64 fields, Int32,
//! UInt32 or Int64 connectivity, UInt8 cell types) is decoded straight into the vector that
//! is returned, so a large file's arrays exist once in memory (`decode_into_target`); the
//! others are converted a piece of `DECODE_PIECE` values at a time.

use std::ops::Range;

use super::{Floats, Indices};

/// A numeric type of VTK's data arrays. `ALL` is the one list of them.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum ScalarType {
    Int8,
    UInt8,
    Int16,
    UInt16,
    Int32,
    UInt32,
    Int64,
    UInt64,
    Float32,
    Float64,
}

impl ScalarType {
    pub const ALL: [ScalarType; 10] = [
        ScalarType::Int8,
        ScalarType::UInt8,
        ScalarType::Int16,
        ScalarType::UInt16,
        ScalarType::Int32,
        ScalarType::UInt32,
        ScalarType::Int64,
        ScalarType::UInt64,
        ScalarType::Float32,
        ScalarType::Float64,
    ];

    /// The name VTK's XML files give the type (`type="Float32"`).
    pub fn xml_name(self) -> &'static str {
        match self {
            ScalarType::Int8 => "Int8",
            ScalarType::UInt8 => "UInt8",
            ScalarType::Int16 => "Int16",
            ScalarType::UInt16 => "UInt16",
            ScalarType::Int32 => "Int32",
            ScalarType::UInt32 => "UInt32",
            ScalarType::Int64 => "Int64",
            ScalarType::UInt64 => "UInt64",
            ScalarType::Float32 => "Float32",
            ScalarType::Float64 => "Float64",
        }
    }

    pub fn from_xml_name(name: &str) -> Option<ScalarType> {
        ScalarType::ALL.into_iter().find(|t| t.xml_name() == name)
    }

    /// The type of a legacy file's type word (`float`, `vtktypeint64`, ...), lower case.
    /// `vtkIdType` arrays are written as 32-bit ints in legacy files (vtkDataWriter does so
    /// for portability); `long` is taken as 64-bit, as the LP64 systems that write it have.
    pub fn from_legacy_name(name: &str) -> Option<ScalarType> {
        Some(match name {
            "char" | "signed_char" | "vtktypeint8" => ScalarType::Int8,
            "unsigned_char" | "vtktypeuint8" => ScalarType::UInt8,
            "short" | "vtktypeint16" => ScalarType::Int16,
            "unsigned_short" | "vtktypeuint16" => ScalarType::UInt16,
            "int" | "vtkidtype" | "vtktypeint32" => ScalarType::Int32,
            "unsigned_int" | "vtktypeuint32" => ScalarType::UInt32,
            "long" | "vtktypeint64" => ScalarType::Int64,
            "unsigned_long" | "vtktypeuint64" => ScalarType::UInt64,
            "float" | "vtktypefloat32" => ScalarType::Float32,
            "double" | "vtktypefloat64" => ScalarType::Float64,
            _ => return None,
        })
    }

    pub fn size(self) -> usize {
        match self {
            ScalarType::Int8 | ScalarType::UInt8 => 1,
            ScalarType::Int16 | ScalarType::UInt16 => 2,
            ScalarType::Int32 | ScalarType::UInt32 | ScalarType::Float32 => 4,
            ScalarType::Int64 | ScalarType::UInt64 | ScalarType::Float64 => 8,
        }
    }

    pub fn is_float(self) -> bool {
        matches!(self, ScalarType::Float32 | ScalarType::Float64)
    }
}

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum ByteOrder {
    Little,
    Big,
}

impl ByteOrder {
    pub const NATIVE: ByteOrder = if cfg!(target_endian = "big") {
        ByteOrder::Big
    } else {
        ByteOrder::Little
    };
}

/// Values decoded at a time (`decode_into_target`): `fill` is asked for a piece at a time,
/// so that the file's bytes of the whole array are never held beside the result (a mapped
/// file's pages are let go after each: xml.rs), nor, converted, a buffer of them.
const DECODE_PIECE: usize = 1 << 22;

/// A type the arrays are returned as.
pub trait Target: Copy + Default + Send + Sync + 'static {
    /// The file type whose bytes are this type's bytes.
    const SAME: ScalarType;
    /// What the values are called in messages ("integers", "numbers").
    const KIND: &'static str;
    fn from_i64(v: i64) -> Option<Self>;
    fn from_u64(v: u64) -> Option<Self>;
    /// None where the target holds integers only.
    fn from_f64(v: f64) -> Option<Self>;
    fn swap_bytes(self) -> Self;
    /// Parses one ASCII value of an array of file type `ty`.
    fn parse(word: &str, ty: ScalarType) -> Option<Self>;
}

impl Target for f64 {
    const SAME: ScalarType = ScalarType::Float64;
    const KIND: &'static str = "numbers";
    fn from_i64(v: i64) -> Option<f64> {
        Some(v as f64)
    }
    fn from_u64(v: u64) -> Option<f64> {
        Some(v as f64)
    }
    fn from_f64(v: f64) -> Option<f64> {
        Some(v)
    }
    fn swap_bytes(self) -> f64 {
        f64::from_bits(self.to_bits().swap_bytes())
    }
    /// A Float32 array's text is read as float32 (what VTK holds), then widened.
    fn parse(word: &str, ty: ScalarType) -> Option<f64> {
        match ty {
            ScalarType::Float32 => word.parse::<f32>().ok().map(f64::from),
            _ => word.parse().ok(),
        }
    }
}

impl Target for i64 {
    const SAME: ScalarType = ScalarType::Int64;
    const KIND: &'static str = "integers";
    fn from_i64(v: i64) -> Option<i64> {
        Some(v)
    }
    fn from_u64(v: u64) -> Option<i64> {
        i64::try_from(v).ok()
    }
    fn from_f64(_v: f64) -> Option<i64> {
        None
    }
    fn swap_bytes(self) -> i64 {
        i64::swap_bytes(self)
    }
    fn parse(word: &str, _ty: ScalarType) -> Option<i64> {
        word.parse().ok()
    }
}

impl Target for u8 {
    const SAME: ScalarType = ScalarType::UInt8;
    const KIND: &'static str = "integers from 0 to 255";
    fn from_i64(v: i64) -> Option<u8> {
        u8::try_from(v).ok()
    }
    fn from_u64(v: u64) -> Option<u8> {
        u8::try_from(v).ok()
    }
    fn from_f64(_v: f64) -> Option<u8> {
        None
    }
    fn swap_bytes(self) -> u8 {
        self
    }
    fn parse(word: &str, ty: ScalarType) -> Option<u8> {
        i64::parse(word, ty).and_then(u8::from_i64)
    }
}

impl Target for f32 {
    const SAME: ScalarType = ScalarType::Float32;
    const KIND: &'static str = "numbers";
    fn from_i64(v: i64) -> Option<f32> {
        Some(v as f32)
    }
    fn from_u64(v: u64) -> Option<f32> {
        Some(v as f32)
    }
    fn from_f64(v: f64) -> Option<f32> {
        Some(v as f32)
    }
    fn swap_bytes(self) -> f32 {
        f32::from_bits(self.to_bits().swap_bytes())
    }
    fn parse(word: &str, _ty: ScalarType) -> Option<f32> {
        word.parse().ok()
    }
}

impl Target for u32 {
    const SAME: ScalarType = ScalarType::UInt32;
    const KIND: &'static str = "integers from 0 to 2^32 - 1";
    fn from_i64(v: i64) -> Option<u32> {
        u32::try_from(v).ok()
    }
    fn from_u64(v: u64) -> Option<u32> {
        u32::try_from(v).ok()
    }
    fn from_f64(_v: f64) -> Option<u32> {
        None
    }
    fn swap_bytes(self) -> u32 {
        u32::swap_bytes(self)
    }
    fn parse(word: &str, ty: ScalarType) -> Option<u32> {
        i64::parse(word, ty).and_then(u32::from_i64)
    }
}

/// The bytes of a slice of targets, to decode a file's bytes into.
fn as_bytes_mut<T: Target>(values: &mut [T]) -> &mut [u8] {
    // SAFETY: T is u8, u32, i64, f32 or f64 (the only `Target`s): plain numbers without
    // padding, for which every byte pattern is a valid value, and u8 has alignment 1.
    unsafe {
        std::slice::from_raw_parts_mut(
            values.as_mut_ptr().cast::<u8>(),
            std::mem::size_of_val(values),
        )
    }
}

/// `count` values of type `ty` in `order`, as T: `fill(range, out)` writes the file's bytes
/// `range` of the values (of `count * ty.size()` in all) into `out`.
///
/// The result has room for one more value, so that an offsets array can take its leading
/// 0 without a second copy (`Vec::insert` then moves the values in place).
pub fn decode_into_target<T: Target>(
    count: usize,
    ty: ScalarType,
    order: ByteOrder,
    fill: impl Fn(Range<usize>, &mut [u8]) -> Result<(), String>,
) -> Result<Vec<T>, String> {
    check_kind::<T>(ty)?;
    if ty == T::SAME {
        return decode_same(count, order, fill);
    }
    let mut values = Vec::with_capacity(count + 1);
    let mut bytes = Vec::new();
    for start in (0..count).step_by(DECODE_PIECE) {
        let n = DECODE_PIECE.min(count - start);
        bytes.resize(n * ty.size(), 0);
        fill(start * ty.size()..(start + n) * ty.size(), &mut bytes)?;
        convert_into(&mut values, &bytes, ty, order, start)?;
    }
    Ok(values)
}

/// `count` values whose bytes are T's, decoded straight into the result.
fn decode_same<T: Target>(
    count: usize,
    order: ByteOrder,
    fill: impl Fn(Range<usize>, &mut [u8]) -> Result<(), String>,
) -> Result<Vec<T>, String> {
    let mut values = Vec::with_capacity(count + 1);
    values.resize(count, T::default());
    let piece = DECODE_PIECE * std::mem::size_of::<T>();
    for (k, bytes) in as_bytes_mut(&mut values).chunks_mut(piece).enumerate() {
        fill(k * piece..k * piece + bytes.len(), bytes)?;
    }
    if order != ByteOrder::NATIVE {
        values.iter_mut().for_each(|v| *v = v.swap_bytes());
    }
    Ok(values)
}

/// `count` vertex indices of type `ty` (`decode_into_target`'s `fill`): u32 where every one
/// fits, else i64. An Int32 array is decoded straight into u32, its non-negative values
/// being the same bits; one with a negative index is decoded again, as i64.
pub fn decode_indices(
    count: usize,
    ty: ScalarType,
    order: ByteOrder,
    fill: impl Fn(Range<usize>, &mut [u8]) -> Result<(), String>,
) -> Result<Indices, String> {
    check_kind::<i64>(ty)?;
    let narrow = if ty == ScalarType::Int32 {
        decode_same::<u32>(count, order, &fill)?
            .into_iter()
            .map(|v| (v < 1 << 31).then_some(v))
            .collect::<Option<Vec<u32>>>()
    } else {
        // An index that does not fit is an error here; then read as i64 (which names a
        // truncated or corrupt array again).
        decode_into_target::<u32>(count, ty, order, &fill).ok()
    };
    match narrow {
        Some(v) => Ok(Indices::U32(v)),
        None => decode_into_target::<i64>(count, ty, order, fill).map(Indices::I64),
    }
}

/// `count` values of type `ty` (`decode_into_target`'s `fill`), f32 if the file stores
/// Float32, else f64.
pub fn decode_floats(
    count: usize,
    ty: ScalarType,
    order: ByteOrder,
    fill: impl Fn(Range<usize>, &mut [u8]) -> Result<(), String>,
) -> Result<Floats, String> {
    Ok(match ty {
        ScalarType::Float32 => Floats::F32(decode_into_target(count, ty, order, fill)?),
        _ => Floats::F64(decode_into_target(count, ty, order, fill)?),
    })
}

/// An ASCII array's `count` floats (`parse_ascii`), f32 if of type Float32, else f64.
pub fn parse_floats(text: &str, ty: ScalarType, count: Option<usize>) -> Result<Floats, String> {
    Ok(match ty {
        ScalarType::Float32 => Floats::F32(parse_ascii(text, ty, count)?),
        _ => Floats::F64(parse_ascii(text, ty, count)?),
    })
}

/// An ASCII array's `count` vertex indices (`parse_ascii`): u32 where every one fits, else i64.
pub fn parse_indices(text: &str, ty: ScalarType, count: Option<usize>) -> Result<Indices, String> {
    match parse_ascii::<u32>(text, ty, count) {
        Ok(v) => Ok(Indices::U32(v)),
        Err(_) => parse_ascii::<i64>(text, ty, count).map(Indices::I64),
    }
}

/// Floating-point arrays cannot be vertex indices, offsets or cell types.
pub fn check_kind<T: Target>(ty: ScalarType) -> Result<(), String> {
    if ty.is_float() && T::from_f64(0.0).is_none() {
        return Err(format!(
            "it holds {} values where {} are needed",
            ty.xml_name(),
            T::KIND
        ));
    }
    Ok(())
}

/// The values of `bytes` (type `ty`, byte order `order`) appended to `out` as T; an error
/// names the first value T cannot hold (counted from `first`).
fn convert_into<T: Target>(
    out: &mut Vec<T>,
    bytes: &[u8],
    ty: ScalarType,
    order: ByteOrder,
    first: usize,
) -> Result<(), String> {
    macro_rules! each {
        ($src:ty, $widen:ident, $via:ty) => {{
            const N: usize = std::mem::size_of::<$src>();
            for (i, chunk) in bytes.chunks_exact(N).enumerate() {
                let raw: [u8; N] = chunk.try_into().expect("chunks_exact gives N bytes");
                let v = match order {
                    ByteOrder::Little => <$src>::from_le_bytes(raw),
                    ByteOrder::Big => <$src>::from_be_bytes(raw),
                };
                out.push(T::$widen(v as $via).ok_or_else(|| {
                    format!(
                        "value {} ({v}) is not one of the {} it must be",
                        first + i,
                        T::KIND
                    )
                })?);
            }
            Ok(())
        }};
    }
    match ty {
        ScalarType::Int8 => each!(i8, from_i64, i64),
        ScalarType::UInt8 => each!(u8, from_i64, i64),
        ScalarType::Int16 => each!(i16, from_i64, i64),
        ScalarType::UInt16 => each!(u16, from_i64, i64),
        ScalarType::Int32 => each!(i32, from_i64, i64),
        ScalarType::UInt32 => each!(u32, from_i64, i64),
        ScalarType::Int64 => each!(i64, from_i64, i64),
        ScalarType::UInt64 => each!(u64, from_u64, u64),
        ScalarType::Float32 => each!(f32, from_f64, f64),
        ScalarType::Float64 => each!(f64, from_f64, f64),
    }
}

/// Value `i` of an ASCII array of file type `ty`.
pub fn parse_word<T: Target>(word: &str, ty: ScalarType, i: usize) -> Result<T, String> {
    T::parse(word, ty).ok_or_else(|| {
        format!(
            "value {i} ({word:?}) is not one of the {} a {} array holds",
            T::KIND,
            ty.xml_name()
        )
    })
}

/// Parses whitespace-separated ASCII values of file type `ty`, `count` of them when given
/// (an error says how many there are instead), else all of them.
pub fn parse_ascii<T: Target>(
    text: &str,
    ty: ScalarType,
    count: Option<usize>,
) -> Result<Vec<T>, String> {
    check_kind::<T>(ty)?;
    let mut out = Vec::with_capacity(count.unwrap_or(0) + 1);
    for (i, word) in text.split_ascii_whitespace().enumerate() {
        out.push(parse_word(word, ty, i)?);
    }
    match count {
        Some(n) if n != out.len() => Err(format!("{} values, expected {n}", out.len())),
        _ => Ok(out),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `decode_indices` of `bytes`, each value `ty`, in `order`.
    fn indices(bytes: Vec<u8>, ty: ScalarType, order: ByteOrder) -> Result<Indices, String> {
        decode_indices(bytes.len() / ty.size(), ty, order, |range, out| {
            out.copy_from_slice(&bytes[range]);
            Ok(())
        })
    }

    #[test]
    fn indices_are_u32_where_every_one_fits_else_i64() {
        let int32 = |v: &[i32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        let int64 = |v: &[i64]| v.iter().flat_map(|x| x.to_be_bytes()).collect::<Vec<u8>>();
        let (little, big) = (ByteOrder::Little, ByteOrder::Big);
        assert_eq!(
            indices(int32(&[0, 5, i32::MAX]), ScalarType::Int32, little),
            Ok(Indices::U32(vec![0, 5, i32::MAX as u32]))
        );
        // A negative index stays negative, for the caller's check to name.
        assert_eq!(
            indices(int32(&[0, -2]), ScalarType::Int32, little),
            Ok(Indices::I64(vec![0, -2]))
        );
        assert_eq!(
            indices(int64(&[3, u32::MAX as i64]), ScalarType::Int64, big),
            Ok(Indices::U32(vec![3, u32::MAX]))
        );
        assert_eq!(
            indices(int64(&[3, 1 << 32]), ScalarType::Int64, big),
            Ok(Indices::I64(vec![3, 1 << 32]))
        );
        // Over several pieces of decoding, converted: every value in its place.
        let many: Vec<i64> = (0..DECODE_PIECE as i64 + 5).collect();
        let Ok(Indices::U32(read)) = indices(int64(&many), ScalarType::Int64, big) else {
            panic!("u32 indices expected");
        };
        assert!(read.iter().zip(&many).all(|(&a, &b)| i64::from(a) == b));
        assert_eq!(read.len(), many.len());
        // A truncated array is an error, not a fallback that hides it.
        let short = decode_indices(4, ScalarType::Int32, little, |_, _| Err("truncated".into()));
        assert_eq!(short, Err("truncated".to_string()));
    }
}

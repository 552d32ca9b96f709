//! CDR encoding as ROS 2 puts it on the wire and into bags: a 4-byte encapsulation header,
//! then the body in plain (XCDR1) CDR with alignment counted from the end of the header.

use byteorder::{BigEndian, LittleEndian};

use crate::RosMessage;

/// The encapsulation header rmw writes: representation `CDR_LE`, options 0.
const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// At most this many bytes may follow the body: the padding some writers add to round the
/// payload up to a multiple of 4.
const MAX_TRAILING_PADDING: usize = 3;

/// What can go wrong encoding or decoding a message.
#[derive(Debug, thiserror::Error)]
pub enum CdrError {
    /// Fewer bytes than the 4-byte encapsulation header.
    #[error("CDR data of {0} bytes is shorter than the 4-byte encapsulation header")]
    TooShort(usize),
    /// An encapsulation other than `CDR_BE` (`00 00`) or `CDR_LE` (`00 01`).
    #[error(
        "unsupported CDR encapsulation {0:02x} {1:02x} (expected 00 01 for CDR_LE or 00 00 for CDR_BE)"
    )]
    UnsupportedEncapsulation(u8, u8),
    /// More bytes after the message than alignment padding explains.
    #[error("{0} bytes left over after the message (at most {MAX_TRAILING_PADDING} bytes of padding may follow it)")]
    TrailingBytes(usize),
    /// A bounded string or sequence over its bound.
    #[error("bound exceeded: {0}")]
    Bounds(String),
    /// The body is malformed (too short, bad bool, bad UTF-8, ...).
    #[error("CDR: {0}")]
    Encoding(#[from] cdr_encoding::Error),
    /// A JSON value that does not fit the message type (registry conversions only).
    #[error("JSON value does not fit the message type: {0}")]
    Json(#[from] serde_json::Error),
}

/// Encodes `msg` as CDR: the header `00 01 00 00` (CDR_LE), then the little-endian body.
pub fn to_cdr<T: RosMessage>(msg: &T) -> Result<Vec<u8>, CdrError> {
    msg.check_bounds().map_err(CdrError::Bounds)?;
    let mut out = Vec::with_capacity(64);
    out.extend_from_slice(&CDR_LE_HEADER);
    // The serializer counts alignment from the bytes it writes itself, i.e. from the end of
    // the header, as CDR in ROS 2 requires.
    cdr_encoding::to_writer::<T, LittleEndian, _>(&mut out, msg)?;
    Ok(out)
}

/// Decodes CDR bytes (with their encapsulation header, `CDR_LE` or `CDR_BE`) into a `T`.
///
/// Returns an error, never panics, on short or malformed input, on an unknown encapsulation,
/// on more than 3 bytes after the message, and on bounded fields over their bound.
pub fn from_cdr<T: RosMessage>(bytes: &[u8]) -> Result<T, CdrError> {
    if bytes.len() < 4 {
        return Err(CdrError::TooShort(bytes.len()));
    }
    let body = &bytes[4..];
    let (msg, used) = match (bytes[0], bytes[1]) {
        (0x00, 0x01) => cdr_encoding::from_bytes::<T, LittleEndian>(body)?,
        (0x00, 0x00) => cdr_encoding::from_bytes::<T, BigEndian>(body)?,
        (a, b) => return Err(CdrError::UnsupportedEncapsulation(a, b)),
    };
    let trailing = body.len() - used;
    if trailing > MAX_TRAILING_PADDING {
        return Err(CdrError::TrailingBytes(trailing));
    }
    msg.check_bounds().map_err(CdrError::Bounds)?;
    Ok(msg)
}

//! One fingerprint: the 64-bit FNV-1a hash of a byte stream, written as 16 hex digits.
//!
//! Outputs record the fingerprint of the model that made them ([`crate::Model::fingerprint`]), and
//! a sweep's results record that of its spec, model and program version, which resume and merge
//! compare. FNV-1a is not cryptographic: it tells apart texts that differ, which is all that these
//! checks ask, and it is stable across platforms and versions by construction.
//!
//! ```
//! use undulate_core::fingerprint::fnv1a_hex;
//! assert_eq!(fnv1a_hex("".bytes()), "cbf29ce484222325");
//! assert_ne!(fnv1a_hex("a".bytes()), fnv1a_hex("b".bytes()));
//! ```

/// The FNV-1a hash of `bytes` as 16 lower-case hex digits.
pub fn fnv1a_hex(bytes: impl IntoIterator<Item = u8>) -> String {
    format!("{:016x}", fnv1a(bytes))
}

/// The 64-bit FNV-1a hash of `bytes` (for keys; [`fnv1a_hex`] for what is written out).
pub fn fnv1a(bytes: impl IntoIterator<Item = u8>) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    h
}

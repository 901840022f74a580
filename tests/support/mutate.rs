//! The byte-level mutations that every crate's fuzz tests apply to valid inputs (model files,
//! sweep specs, WCON documents and archives, CSV series, oscilloscope exports), written once and
//! included into each of those tests with `#[path = "../../../tests/support/mutate.rs"] mod mutate;`.
//!
//! An edit `(at, op, byte)` is one of: overwrite the byte at `at` (op 0), truncate there (1),
//! insert `byte` there (2), duplicate the piece from `at` to a later point (3), or delete the byte
//! (4). Edits apply in order; an emptied input stops them.

use proptest::prelude::*;

/// One edit: where, which operation, and the byte it writes.
pub type Edit = (prop::sample::Index, u8, u8);

/// One to five edits.
pub fn edits() -> impl Strategy<Value = Vec<Edit>> {
    prop::collection::vec((any::<prop::sample::Index>(), 0u8..5, any::<u8>()), 1..6)
}

/// `seed` with `edits` applied.
pub fn mutate(seed: &[u8], edits: Vec<Edit>) -> Vec<u8> {
    let mut b = seed.to_vec();
    for (at, op, byte) in edits {
        if b.is_empty() {
            break;
        }
        let i = at.index(b.len());
        match op {
            0 => b[i] = byte,
            1 => b.truncate(i),
            2 => b.insert(i, byte),
            3 => {
                let j = at.index(b.len() - i) + i;
                let piece = b[i..j].to_vec();
                b.splice(j..j, piece);
            }
            _ => {
                b.remove(i);
            }
        }
    }
    b
}

/// [`mutate`], read back as text (invalid UTF-8 replaced, as a reader of text would see it).
#[allow(dead_code)]
pub fn mutate_text(seed: &[u8], edits: Vec<Edit>) -> String {
    String::from_utf8_lossy(&mutate(seed, edits)).into_owned()
}

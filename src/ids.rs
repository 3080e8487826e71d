//! Content ids: 16 hex digits of SHA-256, over canonical JSON (run ids,
//! expert-dataset keys) or over text (spec hashes).

use serde::Serialize;
use sha2::{Digest, Sha256};

/// 16 hex digits of SHA-256 over the canonical JSON of `v` (struct fields in
/// declaration order, maps as `BTreeMap`s).
pub fn hash_json<T: Serialize>(v: &T) -> String {
    let s = serde_json::to_string(v).expect("plan types always serialise");
    hash_text(&s)
}

/// 16 hex digits of SHA-256 over `s`.
pub fn hash_text(s: &str) -> String {
    hex::encode(&Sha256::digest(s.as_bytes())[..8])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_are_the_first_eight_bytes_of_sha256() {
        // SHA-256("abc") = ba7816bf8f01cfea 414140de5dae2223 ...
        assert_eq!(hash_text("abc"), "ba7816bf8f01cfea");
        assert_eq!(hash_json(&"abc"), hash_text("\"abc\""));
    }
}

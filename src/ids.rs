//! Content ids: 16 hex digits of SHA-256, over canonical JSON (run ids,
//! expert-dataset keys) or over text (spec hashes).
//!
//! A run config's JSON has a schema version ([`CONFIG_SCHEMA`]), its first
//! field. Schema 2 writes every field, so that an id changes only with the
//! config or with a new schema version; an option added since (driving's
//! `collision`, φ's `phi_scale`) is written only when set, so the runs from before it keep
//! their ids. Schema 1 left out the fields that
//! held their default and had no version field; [`schema1`] keeps its rules,
//! so that the id a store holds for a schema-1 run can be recomputed and the
//! run given its current id (the store's rekeying).

use serde::Serialize;
use sha2::{Digest, Sha256};

/// 16 hex digits of SHA-256 over the canonical JSON of `v` (struct fields in
/// declaration order, maps as `BTreeMap`s).
pub fn hash_json<T: Serialize>(v: &T) -> String {
    let s = serde_json::to_string(v).expect("plan types always serialise");
    hash_text(&s)
}

/// The schema version of the run configs this binary writes.
pub const CONFIG_SCHEMA: u32 = 2;

/// [`hash_json`] as schema 1 wrote it: the fields that schema 1 left out at
/// their default are left out.
pub fn hash_json_schema1<T: Serialize>(v: &T) -> String {
    schema1::serialising(|| hash_json(v))
}

/// Schema 1's serialisation rules, frozen: the `skip_serializing_if`
/// predicates of the fields that schema 1 left out at their default. They
/// skip only while [`schema1::serialising`] runs; otherwise every field is
/// written.
pub mod schema1 {
    use std::cell::Cell;

    thread_local! {
        static ACTIVE: Cell<bool> = const { Cell::new(false) };
    }

    /// Runs `f` with schema 1's rules in force on this thread.
    pub fn serialising<R>(f: impl FnOnce() -> R) -> R {
        struct Reset(bool);
        impl Drop for Reset {
            fn drop(&mut self) {
                ACTIVE.with(|a| a.set(self.0));
            }
        }
        let _reset = Reset(ACTIVE.with(|a| a.replace(true)));
        f()
    }

    /// Whether schema 1's rules are in force (the version field itself is
    /// one of the fields schema 1 did not have).
    pub fn active<T>(_: &T) -> bool {
        ACTIVE.with(Cell::get)
    }

    /// The version of a config that has no version field.
    pub fn version() -> u32 {
        1
    }

    /// Schema 1 left the value out at the type's default.
    pub fn is_default<T: Default + PartialEq>(v: &T) -> bool {
        active(v) && *v == T::default()
    }

    /// Schema 1 left an absent option out.
    pub fn none<T>(v: &Option<T>) -> bool {
        active(v) && v.is_none()
    }

    /// Schema 1 left a flag that defaults to true out when true.
    pub fn is_true(v: &bool) -> bool {
        active(v) && *v
    }

    /// Schema 1 left a weight that defaults to 1 out when 1.
    pub fn is_one(v: &f64) -> bool {
        active(v) && *v == 1.0
    }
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

    #[derive(Serialize)]
    struct Example {
        #[serde(skip_serializing_if = "schema1::none")]
        a: Option<u8>,
        #[serde(skip_serializing_if = "schema1::is_default")]
        b: bool,
    }

    #[test]
    fn schema_one_leaves_out_only_its_defaults_and_only_while_asked() {
        let e = Example { a: None, b: false };
        assert_eq!(
            serde_json::to_string(&e).unwrap(),
            r#"{"a":null,"b":false}"#
        );
        let one = schema1::serialising(|| serde_json::to_string(&e).unwrap());
        assert_eq!(one, "{}");
        assert_eq!(hash_json_schema1(&e), hash_text("{}"));
        let set = Example {
            a: Some(1),
            b: true,
        };
        let one = schema1::serialising(|| serde_json::to_string(&set).unwrap());
        assert_eq!(one, r#"{"a":1,"b":true}"#);
        // The rules are lifted again afterwards, even after a panic inside.
        let _ = std::panic::catch_unwind(|| schema1::serialising(|| panic!("inside")));
        assert_eq!(
            serde_json::to_string(&e).unwrap(),
            r#"{"a":null,"b":false}"#
        );
    }
}

//! Environment and method names as the paper writes them (Table 2, Figures 3–5).
//! Labels the paper does not have are shown as they are.

/// "blocked-half-cheetah" → "Blocked Half-Cheetah".
pub fn env_title(label: &str) -> String {
    match crate::envs::mujoco::lookup(label) {
        Some(t) => t.title(),
        None => label,
    }
    .to_string()
}

/// "infogail-icrl" → "InfoGAIL-ICRL".
pub fn method_title(label: &str) -> String {
    match label {
        "b2cl" => "B2CL",
        "meicrl" => "MEICRL",
        "infogail-icrl" => "InfoGAIL-ICRL",
        "mmicrl-ld" => "MMICRL-LD",
        "mmicrl" => "MMICRL",
        other => other,
    }
    .to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_names_and_pass_through() {
        assert_eq!(env_title("blocked-half-cheetah"), "Blocked Half-Cheetah");
        assert_eq!(env_title("blocked-walker"), "Blocked Walker");
        assert_eq!(env_title("my-env"), "my-env");
        assert_eq!(method_title("infogail-icrl"), "InfoGAIL-ICRL");
        assert_eq!(method_title("mmicrl-ld"), "MMICRL-LD");
        assert_eq!(method_title("mmicrl-mislabel"), "mmicrl-mislabel");
    }
}

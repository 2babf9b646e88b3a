//! Bounds on what a peer may send, in one place: the services refuse anything beyond them with
//! a coded error (or drop it with a log, for publications) before doing work on it.

/// Most bytes of any input an error message or a log line quotes: a longer input is cut at a
/// character boundary and marked with its full length, so a 1 MB field gives a short error.
pub const MAX_QUOTE_BYTES: usize = 200;

/// `s` as an error message quotes it: unchanged up to [`MAX_QUOTE_BYTES`], else its first
/// characters (at most that many bytes) followed by `… (N bytes)`.
pub fn quote(s: &str) -> std::borrow::Cow<'_, str> {
    if s.len() <= MAX_QUOTE_BYTES {
        return s.into();
    }
    let mut end = MAX_QUOTE_BYTES;
    while !s.is_char_boundary(end) {
        end -= 1;
    }
    format!("{}… ({} bytes)", &s[..end], s.len()).into()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quotes_are_cut_at_a_character_boundary() {
        assert_eq!(quote("short"), "short");
        let long = "é".repeat(1_000_000);
        let q = quote(&long);
        assert!(q.len() <= MAX_QUOTE_BYTES + 32, "{}", q.len());
        assert!(q.ends_with("… (2000000 bytes)"), "{q}");
        assert!(q.starts_with("éé"));
    }
}

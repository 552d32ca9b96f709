//! Helpers for the generated `RosMessage::check_bounds`.

/// Checks that a bounded sequence has at most `bound` elements.
pub fn check_len(field: &str, len: usize, bound: usize) -> Result<(), String> {
    if len > bound {
        Err(format!("{field}: {len} elements exceed the bound {bound}"))
    } else {
        Ok(())
    }
}

/// Checks that a bounded string has at most `bound` bytes.
pub fn check_str(field: &str, s: &str, bound: usize) -> Result<(), String> {
    if s.len() > bound {
        Err(format!(
            "{field}: string of {} bytes exceeds the bound {bound}",
            s.len()
        ))
    } else {
        Ok(())
    }
}

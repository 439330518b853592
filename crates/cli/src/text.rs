//! Wording of the summaries: counts with the right plural.

/// `n` and the noun, singular for exactly one: `1 thread`, `2 threads`, `0 threads`.
pub fn count(n: impl Into<u64>, singular: &str, plural: &str) -> String {
    let n = n.into();
    if n == 1 { format!("1 {singular}") } else { format!("{n} {plural}") }
}

/// [`count`] for a `usize`.
pub fn count_usize(n: usize, singular: &str, plural: &str) -> String {
    count(n as u64, singular, plural)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_is_singular() {
        assert_eq!(count(1u32, "thread", "threads"), "1 thread");
        assert_eq!(count(0u32, "thread", "threads"), "0 threads");
        assert_eq!(count_usize(3, "mesh", "meshes"), "3 meshes");
    }
}

//! "Did you mean": the closest known name to a misspelt one, for every error that names an
//! unknown key, column, neuron or class (model files, sweep specs, lesions, sweep plots).
//!
//! One measure for all of them, so that a typo gets the same hint wherever it is made:
//! normalised Damerau-Levenshtein similarity (1 minus the edit distance, transpositions
//! counted as one edit, over the longer length), and a candidate only when at least half of
//! it survives ([`THRESHOLD`]). Edit distance rather than Jaro-Winkler because it sees a
//! transposition in a short word (`gpa` for `gap`), which Jaro's matching window misses.
//!
//! ```
//! use undulate_core::suggest::{closest, did_you_mean};
//! assert_eq!(closest("gpa", ["gap", "drive"]), Some("gap"));
//! assert_eq!(closest("zzz", ["gap", "drive"]), None);
//! assert_eq!(did_you_mean("strenght", ["strength", "dt"]), " (did you mean `strength`?)");
//! assert_eq!(did_you_mean("zzz", ["strength"]), "");
//! ```

/// The smallest similarity (0..=1) at which a candidate is offered.
pub const THRESHOLD: f64 = 0.5;

/// The candidate most similar to `word`, if any is at least [`THRESHOLD`] similar (the last of
/// equally similar ones).
pub fn closest<'a>(word: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let mut best: Option<(f64, &'a str)> = None;
    for c in candidates {
        let s = strsim::normalized_damerau_levenshtein(word, c);
        if s >= THRESHOLD && best.is_none_or(|(b, _)| s >= b) {
            best = Some((s, c));
        }
    }
    best.map(|(_, c)| c)
}

/// `" (did you mean `NAME`?)"` for the [`closest`] candidate, or an empty string: the tail of
/// an error message.
pub fn did_you_mean<'a>(word: &str, candidates: impl IntoIterator<Item = &'a str>) -> String {
    closest(word, candidates)
        .map(|c| format!(" (did you mean `{c}`?)"))
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transpositions_and_single_edits_are_found_far_words_are_not() {
        assert_eq!(
            closest("simulaton", ["simulation", "solver"]),
            Some("simulation")
        );
        assert_eq!(closest("rtool", ["rtol", "atol"]), Some("rtol"));
        assert_eq!(closest("stp", ["from", "to", "step"]), Some("step"));
        assert_eq!(closest("anything", []), None);
        assert_eq!(closest("body", ["xxxxxxxx"]), None);
    }
}

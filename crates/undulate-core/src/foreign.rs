//! Text that goes into files other programs read (ngspice netlists, XPPAUT `.ode` files, CSV
//! comment lines, SVG comments): the one place that decides what a user's string (a model's path,
//! a `--set` override, a file name) may become there, so that no string can end a comment line
//! and start a command of that program.
//!
//! Two rules: free text goes only into comments, through [`comment_line`] (or [`xml_comment`]),
//! which cannot end the comment; a string that a program reads as a word of its own language
//! (ngspice's `wrdata FILE`) is checked by [`check_word`] and refused, not altered, when it
//! could be read as anything else.

/// `s` as the text of a one-line comment: every control character (newline, carriage return,
/// tab, form feed, NUL, ...; Unicode's category Cc) and the Unicode line breaks (U+0085, U+2028,
/// U+2029) become a space, so the comment ends where its line ends.
///
/// ```
/// use undulate_core::foreign::comment_line;
/// assert_eq!(comment_line("a\nshell rm -rf x\r\u{2028}b"), "a shell rm -rf x  b");
/// ```
pub fn comment_line(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_control() || matches!(c, '\u{2028}' | '\u{2029}') {
                ' '
            } else {
                c
            }
        })
        .collect()
}

/// `s` as the text of an XML comment (`<!-- ... -->`): a [`comment_line`], with no `--` (which
/// XML comments cannot hold) and no `-` at its end.
///
/// ```
/// use undulate_core::foreign::xml_comment;
/// assert_eq!(xml_comment("a---b-"), "a- - -b- ");
/// assert!(!xml_comment("--->\n<x/>").contains("--"));
/// ```
pub fn xml_comment(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in comment_line(s).chars() {
        if c == '-' && out.ends_with('-') {
            out.push(' ');
        }
        out.push(c);
    }
    if out.ends_with('-') {
        out.push(' ');
    }
    out
}

/// Characters a [`check_word`] word may hold besides letters and digits.
pub const WORD_PUNCTUATION: &str = "._/+-:~,@%=";

/// Why [`check_word`] refused a word; `Display` says why in one line.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum WordError {
    /// The word is empty.
    #[error("it is empty")]
    Empty,
    /// The word is longer than 4096 bytes.
    #[error("it is {bytes} bytes long, more than 4096")]
    TooLong {
        /// Its length in bytes.
        bytes: usize,
    },
    /// The word holds a character outside letters, digits and [`WORD_PUNCTUATION`].
    #[error(
        "it holds {found:?}, and another program would read it as something other than one word \
         (letters, digits and {} only)",
        WORD_PUNCTUATION
    )]
    Character {
        /// The first such character.
        found: char,
    },
}

/// Checks that `s` can stand unquoted as one word in another program's command language (a file
/// name after ngspice's `wrdata`, ...): not empty, at most 4096 bytes, only letters, digits
/// (any script) and `._/+-:~,@%=`. So no space, quote, `;`, `$`, `\`, backquote, bracket or
/// control character, none of which every such language reads alike. The error says why.
///
/// ```
/// use undulate_core::foreign::{check_word, WordError};
/// assert!(check_word("out/run_1.data").is_ok());
/// assert_eq!(check_word("a b"), Err(WordError::Character { found: ' ' }));
/// assert!(check_word("x.data\nshell touch pwned").is_err());
/// ```
pub fn check_word(s: &str) -> Result<(), WordError> {
    if s.is_empty() {
        return Err(WordError::Empty);
    }
    if s.len() > 4096 {
        return Err(WordError::TooLong { bytes: s.len() });
    }
    match s
        .chars()
        .find(|&c| !(c.is_alphanumeric() || WORD_PUNCTUATION.contains(c)))
    {
        Some(found) => Err(WordError::Character { found }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_control_character_survives_in_a_comment() {
        for c in (0u32..0x110000).filter_map(char::from_u32) {
            let s = format!("a{c}b");
            let line = comment_line(&s);
            assert!(
                !line
                    .chars()
                    .any(|x| x.is_control() || x == '\u{2028}' || x == '\u{2029}'),
                "{c:?}"
            );
            assert_eq!(line.lines().count(), 1, "{c:?}");
            let x = xml_comment(&format!("{s}--{c}-"));
            assert!(!x.contains("--") && !x.ends_with('-'), "{x:?}");
        }
        assert_eq!(comment_line("plain text, kept"), "plain text, kept");
    }

    #[test]
    fn words_are_refused_with_the_reason() {
        for ok in [
            "undulate_circuit.data",
            "/tmp/a-b/c+d.dat",
            "données.dat",
            "C:x",
        ] {
            assert!(check_word(ok).is_ok(), "{ok}");
        }
        for bad in [
            "", "a b", "a\tb", "a\nb", "a\rb", "a;b", "$HOME", "`x`", "a\"b", "a'b", "a\\b", "(x)",
            "a\0b", "a{b}",
        ] {
            let e = check_word(bad).unwrap_err().to_string();
            assert!(!e.contains('\n'), "{e}");
        }
        assert_eq!(check_word(""), Err(WordError::Empty));
        assert_eq!(
            check_word(&"a".repeat(4097)),
            Err(WordError::TooLong { bytes: 4097 })
        );
        assert_eq!(check_word("a;b"), Err(WordError::Character { found: ';' }));
        assert_eq!(check_word("").unwrap_err().to_string(), "it is empty");
        assert_eq!(
            check_word(&"a".repeat(4097)).unwrap_err().to_string(),
            "it is 4097 bytes long, more than 4096"
        );
        assert_eq!(
            check_word("a;b").unwrap_err().to_string(),
            "it holds ';', and another program would read it as something other than one word \
             (letters, digits and ._/+-:~,@%= only)"
        );
    }
}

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

/// Checks that `s` can stand unquoted as one word in another program's command language (a file
/// name after ngspice's `wrdata`, ...): not empty, at most 4096 bytes, only letters, digits
/// (any script) and `._/+-:~,@%=`. So no space, quote, `;`, `$`, `\`, backquote, bracket or
/// control character, none of which every such language reads alike. The error says why.
///
/// ```
/// use undulate_core::foreign::check_word;
/// assert!(check_word("out/run_1.data").is_ok());
/// assert!(check_word("x.data\nshell touch pwned").is_err());
/// assert!(check_word("a b").is_err());
/// ```
pub fn check_word(s: &str) -> Result<(), String> {
    if s.is_empty() {
        return Err("it is empty".into());
    }
    if s.len() > 4096 {
        return Err(format!("it is {} bytes long, more than 4096", s.len()));
    }
    match s
        .chars()
        .find(|&c| !(c.is_alphanumeric() || WORD_PUNCTUATION.contains(c)))
    {
        Some(c) => Err(format!(
            "it holds {c:?}, and another program would read it as something other than one word \
             (letters, digits and {WORD_PUNCTUATION} only)"
        )),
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
            let e = check_word(bad).unwrap_err();
            assert!(!e.contains('\n'), "{e}");
        }
        assert!(check_word(&"a".repeat(4097)).is_err());
    }
}

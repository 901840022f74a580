//! WCON unit strings (`"mm"`, `"0.04*s"`, `"micrometres"`, `"in/72"`, `"%"`, ...) and their
//! conversion to the reader's standard units.
//!
//! The grammar is the spec's (`WCON_format.md`, section "Units"): unit words with an optional SI
//! prefix, numbers, `*`, `/`, `^` with integer powers and parentheses. A word is either an
//! abbreviation with an abbreviated prefix (`ms`, `um`, `µm`, `mrad`) or a full name with a full
//! prefix (`milliseconds`, `micrometre`), never a mix (`msecond` is refused); full names may be
//! plural; capitalisation matters (`mm` is a millimetre, `Mm` a megametre), except that the
//! temperature scales, proper names, may be capitalised (`Celsius`).
//!
//! Standard units: seconds (time), millimetres (length), degrees Celsius (temperature), radians
//! (angle); `%` is the number 0.01, so percentages become fractions. A lone temperature unit
//! converts with its zero (68 F is 20 C); inside a compound unit (`K/s`) only its size counts.

/// Exponents of time, length, temperature and angle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Dimension(pub [i32; 4]);

impl Dimension {
    /// Time (seconds).
    pub const TIME: Dimension = Dimension([1, 0, 0, 0]);
    /// Length (millimetres).
    pub const LENGTH: Dimension = Dimension([0, 1, 0, 0]);
    /// Temperature (degrees Celsius).
    pub const TEMPERATURE: Dimension = Dimension([0, 0, 1, 0]);
    /// Angle (radians).
    pub const ANGLE: Dimension = Dimension([0, 0, 0, 1]);
    /// A pure number.
    pub const NONE: Dimension = Dimension([0, 0, 0, 0]);

    fn add(self, o: Dimension, sign: i32) -> Dimension {
        let mut d = self.0;
        for (a, b) in d.iter_mut().zip(o.0) {
            *a += sign * b;
        }
        Dimension(d)
    }

    /// The standard unit of this dimension as a WCON unit string: `"s"`, `"mm"`, `"mm/s"`,
    /// `"1"`.
    pub fn standard_unit(self) -> String {
        const NAMES: [&str; 4] = ["s", "mm", "C", "rad"];
        let part = |sign: i32| -> Vec<String> {
            NAMES
                .iter()
                .zip(self.0)
                .filter(|(_, e)| e * sign > 0)
                .map(|(n, e)| match e.abs() {
                    1 => n.to_string(),
                    p => format!("{n}^{p}"),
                })
                .collect()
        };
        let (num, den) = (part(1), part(-1));
        let num = if num.is_empty() {
            "1".to_string()
        } else {
            num.join("*")
        };
        if den.is_empty() {
            num
        } else {
            format!("{num}/{}", den.join("/"))
        }
    }

    /// What the dimension is called in errors.
    pub fn describe(self) -> String {
        match self {
            Dimension::TIME => "a time".into(),
            Dimension::LENGTH => "a length".into(),
            Dimension::TEMPERATURE => "a temperature".into(),
            Dimension::ANGLE => "an angle".into(),
            Dimension::NONE => "a pure number".into(),
            d => format!("a quantity in {}", d.standard_unit()),
        }
    }
}

/// Why [`Unit::parse`] refused a unit string. `Display` says what is wrong, without the string
/// itself (the reader's error names the field and quotes its value before it).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum UnitError {
    /// A character that no part of a unit string is made of.
    #[error("unexpected character {found:?}")]
    Character {
        /// The character.
        found: char,
    },
    /// Digits and points that do not read as a number (`1.2.3`).
    #[error("{text:?} is not a number")]
    Number {
        /// The text read as a number.
        text: String,
    },
    /// A part where the grammar has none (`mm)`, `*mm`).
    #[error("unexpected {found}")]
    Unexpected {
        /// The part.
        found: Token,
    },
    /// A power that is not a whole number from -64 to 64 (`mm^0.5`).
    #[error("a power must be a whole number from -64 to 64, found {found}")]
    Power {
        /// What stands after `^`.
        found: Token,
    },
    /// Nothing after `^`.
    #[error("a power is missing after '^'")]
    PowerMissing,
    /// The string ends where the grammar wants a number, a word or `(` (`2*`).
    #[error("the unit ends early")]
    EndsEarly,
    /// Parentheses nested deeper than the parser accepts.
    #[error("parentheses nested more than {} deep", MAX_DEPTH)]
    TooDeep,
    /// A `(` without its `)`.
    #[error("a '(' is not closed")]
    Unclosed,
    /// A word that is no unit of the specification's (`furlong`, `msecond`).
    #[error("{word:?} is not a unit the WCON specification defines")]
    UnknownWord {
        /// The word.
        word: String,
    },
    /// A unit whose size is zero, negative or not finite (`0*mm`).
    #[error("the unit's size must be a positive finite number")]
    Size {
        /// The size, in standard units.
        factor: f64,
    },
}

/// A parsed unit: `standard = value * factor + zero`.
#[derive(Debug, Clone, PartialEq)]
pub struct Unit {
    /// Standard units per unit.
    pub factor: f64,
    /// The standard value of 0 in this unit (non-zero only for a lone temperature scale).
    pub zero: f64,
    /// What it measures.
    pub dimension: Dimension,
}

impl Unit {
    /// The value `v` (in this unit) in the standard unit of its dimension.
    pub fn to_standard(&self, v: f64) -> f64 {
        v * self.factor + self.zero
    }

    /// Parses a unit string. The error says what is wrong, without the string itself.
    pub fn parse(text: &str) -> Result<Unit, UnitError> {
        let tokens = tokenize(text)?;
        if tokens.is_empty() {
            return Ok(Unit {
                factor: 1.0,
                zero: 0.0,
                dimension: Dimension::NONE,
            });
        }
        let mut p = Parser {
            tokens,
            pos: 0,
            depth: 0,
        };
        let (factor, dimension, lone) = p.expr()?;
        if p.pos != p.tokens.len() {
            return Err(UnitError::Unexpected {
                found: p.tokens[p.pos].clone(),
            });
        }
        if !(factor.is_finite() && factor > 0.0) {
            return Err(UnitError::Size { factor });
        }
        let zero = match lone {
            Some(z) if dimension == Dimension::TEMPERATURE => z,
            _ => 0.0,
        };
        Ok(Unit {
            factor,
            zero,
            dimension,
        })
    }
}

/// A part of a unit string. `Display` names it as errors do: `number 2`, `word "mm"`, `')'`.
#[derive(Debug, Clone, PartialEq)]
pub enum Token {
    /// A number.
    Num(f64),
    /// A unit word, with any prefix.
    Word(String),
    /// One of `*`, `/`, `^`, `(`, `)`.
    Op(char),
}

impl std::fmt::Display for Token {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Token::Num(x) => write!(f, "number {x}"),
            Token::Word(w) => write!(f, "word {w:?}"),
            Token::Op(c) => write!(f, "{c:?}"),
        }
    }
}

fn tokenize(text: &str) -> Result<Vec<Token>, UnitError> {
    let chars: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        if c.is_whitespace() {
            i += 1;
        } else if "*/^()".contains(c) {
            out.push(Token::Op(c));
            i += 1;
        } else if c.is_ascii_digit()
            || c == '.'
            || ((c == '-' || c == '+') && out.last() == Some(&Token::Op('^')))
        {
            let start = i;
            i += 1;
            while i < chars.len() && (chars[i].is_ascii_digit() || chars[i] == '.') {
                i += 1;
            }
            if i < chars.len() && (chars[i] == 'e' || chars[i] == 'E') {
                let mut j = i + 1;
                if j < chars.len() && (chars[j] == '-' || chars[j] == '+') {
                    j += 1;
                }
                if j < chars.len() && chars[j].is_ascii_digit() {
                    i = j;
                    while i < chars.len() && chars[i].is_ascii_digit() {
                        i += 1;
                    }
                }
            }
            let s: String = chars[start..i].iter().collect();
            let x: f64 = s
                .parse()
                .map_err(|_| UnitError::Number { text: s.clone() })?;
            out.push(Token::Num(x));
        } else if c.is_alphabetic() || c == '%' {
            let start = i;
            i += 1;
            while i < chars.len() && chars[i].is_alphabetic() {
                i += 1;
            }
            out.push(Token::Word(chars[start..i].iter().collect()));
        } else {
            return Err(UnitError::Character { found: c });
        }
    }
    Ok(out)
}

struct Parser {
    tokens: Vec<Token>,
    pos: usize,
    depth: usize,
}

/// The deepest nesting of parentheses accepted (a guard for the recursive parser's stack).
const MAX_DEPTH: usize = 16;

/// (factor, dimension, the zero if this is a lone temperature word).
type Parsed = (f64, Dimension, Option<f64>);

impl Parser {
    fn expr(&mut self) -> Result<Parsed, UnitError> {
        let (mut f, mut d, mut lone) = self.power()?;
        while let Some(Token::Op(op @ ('*' | '/'))) = self.tokens.get(self.pos).cloned() {
            self.pos += 1;
            let (g, e, _) = self.power()?;
            // A scalar factor keeps a lone temperature's zero ("C*1" is still Celsius).
            if e != Dimension::NONE {
                lone = None;
            }
            if op == '*' {
                f *= g;
                d = d.add(e, 1);
            } else {
                f /= g;
                d = d.add(e, -1);
            }
        }
        Ok((f, d, lone))
    }

    fn power(&mut self) -> Result<Parsed, UnitError> {
        let (f, d, lone) = self.atom()?;
        if self.tokens.get(self.pos) != Some(&Token::Op('^')) {
            return Ok((f, d, lone));
        }
        self.pos += 1;
        match self.tokens.get(self.pos) {
            Some(Token::Num(p)) if p.fract() == 0.0 && p.abs() <= 64.0 => {
                self.pos += 1;
                let p = *p as i32;
                let mut dim = Dimension::NONE;
                for _ in 0..p.abs() {
                    dim = dim.add(d, p.signum());
                }
                Ok((f.powi(p), dim, if p == 1 { lone } else { None }))
            }
            Some(t) => Err(UnitError::Power { found: t.clone() }),
            None => Err(UnitError::PowerMissing),
        }
    }

    fn atom(&mut self) -> Result<Parsed, UnitError> {
        let t = self
            .tokens
            .get(self.pos)
            .cloned()
            .ok_or(UnitError::EndsEarly)?;
        self.pos += 1;
        match t {
            Token::Num(x) => Ok((x, Dimension::NONE, None)),
            Token::Word(w) => word(&w),
            Token::Op('(') => {
                self.depth += 1;
                if self.depth > MAX_DEPTH {
                    return Err(UnitError::TooDeep);
                }
                let inner = self.expr()?;
                self.depth -= 1;
                if self.tokens.get(self.pos) != Some(&Token::Op(')')) {
                    return Err(UnitError::Unclosed);
                }
                self.pos += 1;
                Ok(inner)
            }
            other => Err(UnitError::Unexpected { found: other }),
        }
    }
}

const FULL_PREFIXES: [(&str, f64); 7] = [
    ("centi", 1e-2),
    ("milli", 1e-3),
    ("micro", 1e-6),
    ("nano", 1e-9),
    ("kilo", 1e3),
    ("mega", 1e6),
    ("giga", 1e9),
];

const SHORT_PREFIXES: [(&str, f64); 9] = [
    ("c", 1e-2),
    ("m", 1e-3),
    ("u", 1e-6),
    ("\u{b5}", 1e-6),
    ("\u{3bc}", 1e-6),
    ("n", 1e-9),
    ("k", 1e3),
    ("M", 1e6),
    ("G", 1e9),
];

/// A unit word without prefix: (factor, dimension, zero for temperature scales).
fn full_name(w: &str) -> Option<Parsed> {
    use std::f64::consts::PI;
    let t = Dimension::TEMPERATURE;
    Some(match w {
        "second" | "seconds" => (1.0, Dimension::TIME, None),
        "minute" | "minutes" => (60.0, Dimension::TIME, None),
        "hour" | "hours" => (3600.0, Dimension::TIME, None),
        "day" | "days" => (86400.0, Dimension::TIME, None),
        "metre" | "metres" | "meter" | "meters" => (1000.0, Dimension::LENGTH, None),
        "inch" | "inches" => (25.4, Dimension::LENGTH, None),
        "foot" | "feet" => (304.8, Dimension::LENGTH, None),
        "micron" | "microns" => (1e-3, Dimension::LENGTH, None),
        "degree" | "degrees" => (PI / 180.0, Dimension::ANGLE, None),
        "radian" | "radians" => (1.0, Dimension::ANGLE, None),
        "percent" => (0.01, Dimension::NONE, None),
        "celsius" | "Celsius" | "centigrade" | "Centigrade" => (1.0, t, Some(0.0)),
        "kelvin" | "Kelvin" | "kelvins" => (1.0, t, Some(-273.15)),
        "fahrenheit" | "Fahrenheit" => (5.0 / 9.0, t, Some(-32.0 * 5.0 / 9.0)),
        _ => return None,
    })
}

/// An abbreviation without prefix.
fn short_name(w: &str) -> Option<Parsed> {
    let t = Dimension::TEMPERATURE;
    Some(match w {
        "s" | "sec" => (1.0, Dimension::TIME, None),
        "min" => (60.0, Dimension::TIME, None),
        "h" | "hr" => (3600.0, Dimension::TIME, None),
        "d" => (86400.0, Dimension::TIME, None),
        "m" => (1000.0, Dimension::LENGTH, None),
        "in" => (25.4, Dimension::LENGTH, None),
        "ft" => (304.8, Dimension::LENGTH, None),
        "deg" => (std::f64::consts::PI / 180.0, Dimension::ANGLE, None),
        "r" | "rad" => (1.0, Dimension::ANGLE, None),
        "%" => (0.01, Dimension::NONE, None),
        "C" => (1.0, t, Some(0.0)),
        "K" => (1.0, t, Some(-273.15)),
        "F" => (5.0 / 9.0, t, Some(-32.0 * 5.0 / 9.0)),
        _ => return None,
    })
}

/// The abbreviations that take a short prefix: every one that the format's reference readers
/// prefix (the Python reader `wcon` prefixes every unit, the Scala reader `s`, `sec`, `m`,
/// `min`, `h` and `d`), besides the angles of this reader. A word is first looked up whole, so
/// `min` is a minute, not a milli-inch.
const PREFIXED_SHORT: [&str; 13] = [
    "s", "sec", "m", "min", "h", "hr", "d", "in", "r", "rad", "K", "C", "F",
];

/// Units that take a prefix (the prefix scales the size; prefixed temperatures have no zero).
fn word(w: &str) -> Result<Parsed, UnitError> {
    if let Some(p) = full_name(w).or_else(|| short_name(w)) {
        return Ok(p);
    }
    for (pre, k) in FULL_PREFIXES {
        if let Some(rest) = w.strip_prefix(pre)
            && let Some((f, d, _)) = full_name(rest).filter(|p| p.1 != Dimension::NONE)
        {
            return Ok((f * k, d, None));
        }
    }
    for (pre, k) in SHORT_PREFIXES {
        if let Some(rest) = w.strip_prefix(pre)
            && let Some((f, d, _)) = short_name(rest).filter(|_| PREFIXED_SHORT.contains(&rest))
        {
            return Ok((f * k, d, None));
        }
    }
    Err(UnitError::UnknownWord {
        word: w.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mm(s: &str) -> f64 {
        let u = Unit::parse(s).unwrap_or_else(|e| panic!("{s}: {e}"));
        assert_eq!(u.dimension, Dimension::LENGTH, "{s}");
        u.factor
    }

    #[test]
    fn every_spelling_of_the_spec_converts() {
        for (s, f) in [
            ("mm", 1.0),
            ("millimetre", 1.0),
            ("millimeters", 1.0),
            ("m", 1000.0),
            ("cm", 10.0),
            ("um", 1e-3),
            ("\u{b5}m", 1e-3),
            ("\u{3bc}m", 1e-3),
            ("micron", 1e-3),
            ("micrometres", 1e-3),
            ("in", 25.4),
            ("12*in", 304.8),
            ("in/72", 25.4 / 72.0),
            ("m*1e-6", 1e-3),
            ("mm/1000", 1e-3),
            ("Mm", 1e9),
            ("(mm)", 1.0),
        ] {
            assert!((mm(s) - f).abs() <= 1e-12 * f, "{s}: {} != {f}", mm(s));
        }
        let t = |s: &str| Unit::parse(s).unwrap();
        assert_eq!(t("0.04*s").factor, 0.04);
        assert_eq!(t("ms").factor, 1e-3);
        assert_eq!(t("milliseconds").factor, 1e-3);
        assert_eq!(t("min").factor, 60.0);
        assert_eq!(t("h").dimension, Dimension::TIME);
        assert_eq!(t("mm/s").dimension.standard_unit(), "mm/s");
        assert_eq!(t("mm^2/s").dimension.standard_unit(), "mm^2/s");
        assert_eq!(t("1/s").dimension.standard_unit(), "1/s");
        assert_eq!(t("%").to_standard(72.0), 0.72);
        assert_eq!(t("").dimension, Dimension::NONE);
        assert_eq!(t("1").factor, 1.0);
        assert!((t("F").to_standard(68.0) - 20.0).abs() < 1e-12);
        assert!((t("Kelvin").to_standard(293.15) - 20.0).abs() < 1e-12);
        assert_eq!(t("K/s").zero, 0.0);
        assert!((t("deg").to_standard(45.0) - std::f64::consts::FRAC_PI_4).abs() < 1e-15);
        assert!(
            (t("mrad").to_standard(785.398_163_397_448_3) - std::f64::consts::FRAC_PI_4).abs()
                < 1e-15
        );
    }

    /// The spellings of the format's two reference readers: the Python package `wcon`
    /// (`measurement_unit.py`: every unit word, a short prefix on an abbreviation, a long one on a
    /// full name) and the Scala reader (`Units.scala`: `NamedUnits`).
    #[test]
    fn every_spelling_the_reference_readers_accept_is_read() {
        let (t, l) = (Dimension::TIME, Dimension::LENGTH);
        let bases: [(&str, f64, Dimension); 27] = [
            ("s", 1.0, t),
            ("sec", 1.0, t),
            ("second", 1.0, t),
            ("seconds", 1.0, t),
            ("min", 60.0, t),
            ("minute", 60.0, t),
            ("minutes", 60.0, t),
            ("h", 3600.0, t),
            ("hr", 3600.0, t),
            ("hour", 3600.0, t),
            ("hours", 3600.0, t),
            ("d", 86400.0, t),
            ("day", 86400.0, t),
            ("days", 86400.0, t),
            ("in", 25.4, l),
            ("inch", 25.4, l),
            ("inches", 25.4, l),
            ("m", 1000.0, l),
            ("metre", 1000.0, l),
            ("meter", 1000.0, l),
            ("metres", 1000.0, l),
            ("meters", 1000.0, l),
            ("micron", 1e-3, l),
            ("microns", 1e-3, l),
            ("foot", 304.8, l),
            ("feet", 304.8, l),
            ("ft", 304.8, l),
        ];
        let check = |s: &str, f: f64, d: Dimension| {
            let u = Unit::parse(s).unwrap_or_else(|e| panic!("{s:?} refused: {e}"));
            assert_eq!(u.dimension, d, "{s}");
            assert!(
                (u.factor - f).abs() <= 1e-12 * f,
                "{s}: {} != {f}",
                u.factor
            );
        };
        let mut n = 0;
        for (b, f, d) in bases {
            check(b, f, d);
            n += 1;
            let full = b.len() > 3 || b == "day";
            let prefixes: &[(&str, f64)] = if full {
                &FULL_PREFIXES
            } else if b == "ft" {
                &[]
            } else {
                &SHORT_PREFIXES
            };
            for (p, k) in prefixes {
                let w = format!("{p}{b}");
                if bases.iter().any(|x| x.0 == w) {
                    continue; // `m` + `in` is the minute
                }
                check(&w, f * k, d);
                n += 1;
            }
        }
        assert!(n > 200, "{n}");
        let c = |s: &str, x: f64| Unit::parse(s).unwrap().to_standard(x);
        for s in ["C", "celsius", "Celsius", "centigrade", "Centigrade"] {
            assert!((c(s, 20.0) - 20.0).abs() < 1e-12, "{s}");
        }
        for s in ["F", "fahrenheit", "Fahrenheit"] {
            assert!((c(s, 68.0) - 20.0).abs() < 1e-12, "{s}");
        }
        for s in ["K", "kelvin"] {
            assert!((c(s, 293.15) - 20.0).abs() < 1e-12, "{s}");
        }
        for s in ["%", "percent"] {
            assert_eq!(c(s, 50.0), 0.5, "{s}");
        }
        assert_eq!(c("", 3.0), 3.0);
    }

    #[test]
    fn mixed_or_unknown_spellings_are_refused() {
        for s in [
            "msecond", "millis", "furlong", "mm^", "mm^0.5", "2*", "mm)", "(mm", "mm#", "0*mm",
            "mms",
        ] {
            assert!(Unit::parse(s).is_err(), "{s} accepted");
        }
    }

    #[test]
    fn each_fault_is_its_own_error_with_its_message() {
        let deep = format!(
            "{}mm{}",
            "(".repeat(MAX_DEPTH + 1),
            ")".repeat(MAX_DEPTH + 1)
        );
        for (s, e, shown) in [
            (
                "mm#",
                UnitError::Character { found: '#' },
                "unexpected character '#'",
            ),
            (
                "1.2.3*mm",
                UnitError::Number {
                    text: "1.2.3".into(),
                },
                "\"1.2.3\" is not a number",
            ),
            (
                "mm)",
                UnitError::Unexpected {
                    found: Token::Op(')'),
                },
                "unexpected ')'",
            ),
            (
                "mm 2",
                UnitError::Unexpected {
                    found: Token::Num(2.0),
                },
                "unexpected number 2",
            ),
            (
                "mm^0.5",
                UnitError::Power {
                    found: Token::Num(0.5),
                },
                "a power must be a whole number from -64 to 64, found number 0.5",
            ),
            (
                "mm^s",
                UnitError::Power {
                    found: Token::Word("s".into()),
                },
                "a power must be a whole number from -64 to 64, found word \"s\"",
            ),
            (
                "mm^",
                UnitError::PowerMissing,
                "a power is missing after '^'",
            ),
            ("2*", UnitError::EndsEarly, "the unit ends early"),
            (
                &deep,
                UnitError::TooDeep,
                "parentheses nested more than 16 deep",
            ),
            ("(mm", UnitError::Unclosed, "a '(' is not closed"),
            (
                "msecond",
                UnitError::UnknownWord {
                    word: "msecond".into(),
                },
                "\"msecond\" is not a unit the WCON specification defines",
            ),
            (
                "0*mm",
                UnitError::Size { factor: 0.0 },
                "the unit's size must be a positive finite number",
            ),
        ] {
            let got = Unit::parse(s).unwrap_err();
            assert_eq!(got, e, "{s}");
            assert_eq!(got.to_string(), shown, "{s}");
        }
    }
}

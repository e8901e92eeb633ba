//! Numbers that remember how they were written.

use std::fmt;

/// What kind of number a command argument is, with its accepted range (used in error messages and
/// property tests).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ArgKind {
    /// An integer between `min` and `max` inclusive (decimal, or hexadecimal with `0x`).
    Int {
        /// Smallest accepted value.
        min: i64,
        /// Largest accepted value.
        max: i64,
    },
    /// A finite decimal number.
    Float,
}

impl fmt::Display for ArgKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Int { min, max } => write!(f, "an integer in {min}..={max}"),
            Self::Float => f.write_str("a number"),
        }
    }
}

/// A number type a command argument can hold.
pub trait Arg: Copy + PartialEq + fmt::Debug + fmt::Display {
    /// The kind and range of the type.
    const KIND: ArgKind;
    /// Parses one token; `None` when it is not a number of this type.
    fn parse_token(token: &str) -> Option<Self>;
}

fn parse_i64(token: &str) -> Option<i64> {
    let (negative, digits) = match token.strip_prefix('-') {
        Some(rest) => (true, rest),
        None => (false, token.strip_prefix('+').unwrap_or(token)),
    };
    let magnitude = match digits.strip_prefix("0x").or_else(|| digits.strip_prefix("0X")) {
        Some(hex) if !hex.is_empty() && hex.bytes().all(|b| b.is_ascii_hexdigit()) => {
            i64::from_str_radix(hex, 16).ok()?
        }
        Some(_) => return None,
        None if !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit()) => {
            digits.parse().ok()?
        }
        None => return None,
    };
    Some(if negative { -magnitude } else { magnitude })
}

macro_rules! int_arg {
    ($($ty:ty),*) => {$(
        impl Arg for $ty {
            const KIND: ArgKind = ArgKind::Int { min: <$ty>::MIN as i64, max: <$ty>::MAX as i64 };
            fn parse_token(token: &str) -> Option<Self> {
                parse_i64(token).and_then(|v| <$ty>::try_from(v).ok())
            }
        }
    )*};
}
int_arg!(u8, u16, u32, i8, i16, i32);

impl Arg for f64 {
    const KIND: ArgKind = ArgKind::Float;
    fn parse_token(token: &str) -> Option<Self> {
        // Rust also accepts "inf" and "NaN"; the firmware's atof would not give a usable value for them.
        let starts_like_number =
            token.bytes().next().is_some_and(|b| b.is_ascii_digit() || b"+-.".contains(&b));
        if !starts_like_number {
            return None;
        }
        match token.parse::<f64>() {
            Ok(v) if v.is_finite() => Some(v),
            _ => parse_i64(token).map(|v| v as f64),
        }
    }
}

/// A command argument: its value and the exact token it was written as, so that a parsed `.cfg`
/// prints back byte for byte (`1.00` stays `1.00`, `0.0` stays `0.0`).
///
/// # Examples
///
/// ```
/// use iwr1843_config::Num;
/// let n: Num<f64> = Num::parse("1.00").unwrap();
/// assert_eq!(n.value(), 1.0);
/// assert_eq!(n.to_string(), "1.00");
/// assert_eq!(Num::new(60.012).to_string(), "60.012");
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Num<T> {
    value: T,
    text: String,
}

impl<T: Arg> Num<T> {
    /// A number written the shortest way Rust formats it.
    pub fn new(value: T) -> Self {
        Self { value, text: value.to_string() }
    }

    /// Parses a token; `None` when it is not a number of type `T`.
    pub fn parse(token: &str) -> Option<Self> {
        T::parse_token(token).map(|value| Self { value, text: token.to_owned() })
    }

    /// The value.
    pub fn value(&self) -> T {
        self.value
    }

    /// The token as written.
    pub fn text(&self) -> &str {
        &self.text
    }
}

impl Num<f64> {
    /// A decimal rounded to at most `decimals` places, trailing zeros removed (`60.012000` → `60.012`),
    /// so that SI-unit arithmetic such as `60.012e12 / 1e12` does not print as `60.01199999999999`.
    pub fn rounded(value: f64, decimals: usize) -> Self {
        let mut text = format!("{value:.decimals$}");
        if text.contains('.') {
            while text.ends_with('0') {
                text.pop();
            }
            if text.ends_with('.') {
                text.pop();
            }
        }
        if text == "-0" {
            text = "0".into();
        }
        let value = text.parse().unwrap_or(value);
        Self { value, text }
    }
}

impl<T> fmt::Display for Num<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.text)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integers_accept_decimal_and_hex_and_reject_out_of_range() {
        assert_eq!(u8::parse_token("15"), Some(15));
        assert_eq!(u32::parse_token("0x1FF0"), Some(0x1ff0));
        assert_eq!(i8::parse_token("-1"), Some(-1));
        assert_eq!(u8::parse_token("256"), None);
        assert_eq!(u8::parse_token("-1"), None);
        assert_eq!(u8::parse_token("1.5"), None);
        assert_eq!(u8::parse_token("0x"), None);
    }

    #[test]
    fn floats_reject_words_and_non_finite_values() {
        assert_eq!(f64::parse_token("57.14"), Some(57.14));
        assert_eq!(f64::parse_token("-.5"), Some(-0.5));
        assert_eq!(f64::parse_token("inf"), None);
        assert_eq!(f64::parse_token("NaN"), None);
        assert_eq!(f64::parse_token("1e999"), None);
        assert_eq!(f64::parse_token("abc"), None);
    }

    #[test]
    fn rounded_trims_float_noise() {
        assert_eq!(Num::rounded(60.012e12 / 1e12, 6).text(), "60.012");
        assert_eq!(Num::rounded(77.0, 6).text(), "77");
        assert_eq!(Num::rounded(-0.0000001, 3).text(), "0");
    }
}

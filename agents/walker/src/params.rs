//! Scenario parameters: numbers with ranges, and unknown keys refused rather than ignored.

use crate::SetupError;

/// The agent's scenario parameters, checked against the keys it knows.
#[derive(Debug, Clone)]
pub struct Params<'a> {
    pairs: &'a [(String, String)],
}

impl<'a> Params<'a> {
    /// Wraps `pairs`, refusing any key outside `known`.
    pub fn new(pairs: &'a [(String, String)], known: &[&str]) -> Result<Self, SetupError> {
        if let Some((key, _)) = pairs.iter().find(|(k, _)| !known.contains(&k.as_str())) {
            return Err(SetupError::UnknownParam { key: key.clone(), known: known.join(", ") });
        }
        Ok(Self { pairs })
    }

    /// The number under `key` (default `default`), which must lie in `[min, max]`.
    pub fn number(&self, key: &str, default: f64, min: f64, max: f64) -> Result<f64, SetupError> {
        let Some((_, text)) = self.pairs.iter().find(|(k, _)| k == key) else {
            return Ok(default);
        };
        let value: f64 =
            text.trim().parse().map_err(|_| SetupError::NotANumber { key: key.to_owned(), value: text.clone() })?;
        if !(value >= min && value <= max) {
            return Err(SetupError::OutOfRange { key: key.to_owned(), value, min, max });
        }
        Ok(value)
    }

    /// The switch under `key` (default `default`): `true` or `false`.
    pub fn flag(&self, key: &str, default: bool) -> Result<bool, SetupError> {
        match self.pairs.iter().find(|(k, _)| k == key).map(|(_, v)| v.trim()) {
            None => Ok(default),
            Some("true") => Ok(true),
            Some("false") => Ok(false),
            Some(other) => Err(SetupError::NotAFlag { key: key.to_owned(), value: other.to_owned() }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(pairs: &[(&str, &str)], expected: Result<f64, &str>) {
        let pairs: Vec<(String, String)> = pairs.iter().map(|(k, v)| ((*k).into(), (*v).into())).collect();
        let got = Params::new(&pairs, &["speed", "tau"]).and_then(|p| p.number("speed", 1.0, 0.0, 2.0));
        assert_eq!(got.map_err(|e| e.to_string()), expected.map_err(str::to_owned));
    }

    #[test]
    fn numbers_defaults_and_errors() {
        check(&[], Ok(1.0));
        check(&[("speed", "1.5")], Ok(1.5));
        check(&[("speed", "fast")], Err("params.speed: \"fast\" is not a number"));
        check(&[("speed", "3")], Err("params.speed: 3 is outside [0, 2]"));
        check(&[("speed", "NaN")], Err("params.speed: NaN is outside [0, 2]"));
        check(&[("sped", "1")], Err("params.sped: unknown parameter (known: speed, tau)"));
    }

    #[test]
    fn flags_defaults_and_errors() {
        let check = |value: Option<&str>, expected: Result<bool, &str>| {
            let pairs: Vec<(String, String)> = value.iter().map(|v| ("give_way".to_owned(), (*v).to_owned())).collect();
            let got = Params::new(&pairs, &["give_way"]).and_then(|p| p.flag("give_way", true));
            assert_eq!(got.map_err(|e| e.to_string()), expected.map_err(str::to_owned));
        };
        check(None, Ok(true));
        check(Some("false"), Ok(false));
        check(Some(" true "), Ok(true));
        check(Some("1"), Err("params.give_way: \"1\" is not true or false"));
    }
}

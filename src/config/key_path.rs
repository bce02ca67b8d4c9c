//! [`KeyPath`]: the one way to name a value of a configuration — `tracking.rho`,
//! `uavs[0].camera.distortion`, `targets[2].motion.route`. Files, `--set`, study axes, results
//! pages and Python overrides all parse and print the same form, so a key in an error message can
//! be pasted back into any of them.

use std::fmt;
use std::str::FromStr;

use super::source::clip;

/// One step of a key path: a table key or an array index.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Segment {
    /// A key of a table.
    Key(String),
    /// An index into an array (0-based).
    Index(usize),
}

/// A path to a value inside a configuration document: keys joined by `.`, array indices in
/// brackets. The empty path names the document itself.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Default, PartialOrd, Ord)]
pub struct KeyPath(Vec<Segment>);

/// A key path that does not parse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "`{text}`: expected a key path like `uavs[0].altitude_m` (keys of letters, digits, `_` and \
     `-` joined by `.`, array indices in brackets)"
)]
pub struct KeyPathError {
    /// The text, clipped.
    pub text: String,
}

impl KeyPath {
    /// The document itself.
    pub fn root() -> Self {
        Self::default()
    }

    /// This path followed by table key `key`.
    pub fn key(&self, key: &str) -> Self {
        let mut p = self.clone();
        p.0.push(Segment::Key(key.to_string()));
        p
    }

    /// This path followed by array index `i`.
    pub fn index(&self, i: usize) -> Self {
        let mut p = self.clone();
        p.0.push(Segment::Index(i));
        p
    }

    /// `self` followed by every segment of `rest`.
    pub fn join(&self, rest: &KeyPath) -> Self {
        let mut p = self.clone();
        p.0.extend(rest.0.iter().cloned());
        p
    }

    /// The segments, outermost first.
    pub fn segments(&self) -> &[Segment] {
        &self.0
    }

    /// Whether this is the document itself.
    pub fn is_root(&self) -> bool {
        self.0.is_empty()
    }

    /// Whether `prefix` is this path or one of its ancestors.
    pub fn starts_with(&self, prefix: &KeyPath) -> bool {
        self.0.starts_with(&prefix.0)
    }

    /// The path without its first `n` segments (`None` when it is shorter).
    pub fn strip_prefix(&self, prefix: &KeyPath) -> Option<KeyPath> {
        self.starts_with(prefix)
            .then(|| KeyPath(self.0[prefix.0.len()..].to_vec()))
    }

    /// The path of the table or array holding this value (`None` for the root).
    pub fn parent(&self) -> Option<KeyPath> {
        let (_, rest) = self.0.split_last()?;
        Some(KeyPath(rest.to_vec()))
    }

    /// The last segment.
    pub fn last(&self) -> Option<&Segment> {
        self.0.last()
    }

    /// The first segment, when it is a key.
    pub fn first_key(&self) -> Option<&str> {
        match self.0.first() {
            Some(Segment::Key(k)) => Some(k),
            _ => None,
        }
    }
}

impl From<Vec<Segment>> for KeyPath {
    fn from(segments: Vec<Segment>) -> Self {
        KeyPath(segments)
    }
}

impl fmt::Display for KeyPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, s) in self.0.iter().enumerate() {
            match s {
                Segment::Key(k) if i == 0 => write!(f, "{k}")?,
                Segment::Key(k) => write!(f, ".{k}")?,
                Segment::Index(n) => write!(f, "[{n}]")?,
            }
        }
        Ok(())
    }
}

fn is_key_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_' || c == '-'
}

impl FromStr for KeyPath {
    type Err = KeyPathError;

    /// `uavs[0].camera.width_px` → segments. Every key must be non-empty; indices are decimal.
    fn from_str(text: &str) -> Result<Self, KeyPathError> {
        let bad = || KeyPathError { text: clip(text) };
        let mut out = Vec::new();
        for part in text.trim().split('.') {
            let (name, mut rest) = part.split_at(part.find('[').unwrap_or(part.len()));
            if name.is_empty() || !name.chars().all(is_key_char) {
                return Err(bad());
            }
            out.push(Segment::Key(name.to_string()));
            while !rest.is_empty() {
                let end = rest.find(']').ok_or_else(bad)?;
                let digits = &rest[1..end];
                if digits.is_empty() || !digits.chars().all(|c| c.is_ascii_digit()) {
                    return Err(bad());
                }
                out.push(Segment::Index(digits.parse().map_err(|_| bad())?));
                rest = &rest[end + 1..];
                if !rest.is_empty() && !rest.starts_with('[') {
                    return Err(bad());
                }
            }
        }
        Ok(KeyPath(out))
    }
}

/// The names in `candidates` nearest to `name` (edit distance at most a third of its length, at
/// least 2), nearest first: what a person probably meant.
pub fn nearest<'a>(name: &str, candidates: &[&'a str]) -> Vec<&'a str> {
    if name.len() > 200 {
        return Vec::new();
    }
    let limit = (name.chars().count() / 3).max(2);
    let mut scored: Vec<(usize, &str)> = candidates
        .iter()
        .map(|c| (edit_distance(name, c), *c))
        .filter(|(d, c)| *d <= limit || c.starts_with(name) || name.starts_with(c))
        .collect();
    scored.sort();
    scored.into_iter().map(|(_, c)| c).take(3).collect()
}

/// Levenshtein distance in characters.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let above = row[j + 1];
            row[j + 1] = (above + 1)
                .min(row[j] + 1)
                .min(diagonal + usize::from(ca != *cb));
            diagonal = above;
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_parse_and_print_back() {
        for text in [
            "tracking.rho",
            "uavs[0].camera.distortion",
            "targets[2].motion.route",
            "consensus.leave[1][0]",
            "q_diag[3]",
            "x",
        ] {
            let p: KeyPath = text.parse().unwrap();
            assert_eq!(p.to_string(), text);
        }
        let p: KeyPath = "uavs[1].camera.width_px".parse().unwrap();
        assert_eq!(
            p.segments(),
            [
                Segment::Key("uavs".into()),
                Segment::Index(1),
                Segment::Key("camera".into()),
                Segment::Key("width_px".into()),
            ]
        );
        assert_eq!(KeyPath::root().key("uavs").index(1).key("camera"), {
            let q: KeyPath = "uavs[1].camera".parse().unwrap();
            q
        });
        assert_eq!(p.parent().unwrap().to_string(), "uavs[1].camera");
        assert!(p.starts_with(&"uavs[1]".parse().unwrap()));
        assert!(!p.starts_with(&"uavs[0]".parse().unwrap()));
        assert_eq!(
            p.strip_prefix(&"uavs".parse().unwrap())
                .unwrap()
                .to_string(),
            "[1].camera.width_px"
        );
    }

    #[test]
    fn malformed_paths_are_refused() {
        for text in [
            "", "a..b", ".a", "a.", "a[", "a[x]", "a[-1]", "a[1]b", "[0]", "a b", "a[]",
        ] {
            assert!(text.parse::<KeyPath>().is_err(), "{text:?} parsed");
        }
        let e = "uavs..x".parse::<KeyPath>().unwrap_err();
        assert!(e.to_string().contains("`uavs..x`"), "{e}");
    }

    #[test]
    fn the_nearest_names_come_first() {
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "abc"), 3);
        let fields = ["altitude_m", "altitude_band_m", "start", "target"];
        assert_eq!(nearest("altitude", &fields)[0], "altitude_m");
        assert_eq!(nearest("strat", &fields), ["start"]);
        assert!(nearest("wingspan_m", &fields).is_empty());
        assert_eq!(nearest("kff", &["lqr", "kf", "imm"]), ["kf"]);
    }
}

//! Fixed-length arrays in scene and scenario files, read strictly.
//!
//! serde reads `[f64; 4]` from a longer TOML array by taking the first four values and dropping
//! the rest without a word. These helpers (for `#[serde(deserialize_with = …)]`) refuse any length
//! but N, so `start = [0, 0, 0, 0, 9]` is an error at that array, not a silent truncation.

use std::fmt;
use std::marker::PhantomData;

use serde::de::{Deserialize, Deserializer, Error, SeqAccess, Visitor};

/// An `[T; N]` that deserializes only from a sequence of exactly N elements.
struct Exact<T, const N: usize>([T; N]);

impl<'de, T: Deserialize<'de>, const N: usize> Deserialize<'de> for Exact<T, N> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct ExactVisitor<T, const N: usize>(PhantomData<T>);
        impl<'de, T: Deserialize<'de>, const N: usize> Visitor<'de> for ExactVisitor<T, N> {
            type Value = Exact<T, N>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                write!(f, "an array of exactly {N} numbers")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
                let mut items = Vec::with_capacity(N);
                while let Some(v) = seq.next_element()? {
                    if items.len() == N {
                        return Err(A::Error::custom(format!(
                            "expected an array of exactly {N} numbers, found more"
                        )));
                    }
                    items.push(v);
                }
                let found = items.len();
                items.try_into().map(Exact).map_err(|_| {
                    A::Error::custom(format!(
                        "expected an array of exactly {N} numbers, found {found}"
                    ))
                })
            }
        }
        d.deserialize_seq(ExactVisitor::<T, N>(PhantomData))
    }
}

/// `[T; N]` from exactly N elements.
pub fn exact<'de, D: Deserializer<'de>, T: Deserialize<'de>, const N: usize>(
    d: D,
) -> Result<[T; N], D::Error> {
    Exact::<T, N>::deserialize(d).map(|e| e.0)
}

/// `Option<[T; N]>` from exactly N elements (with `#[serde(default)]` for the absent case).
pub fn exact_option<'de, D: Deserializer<'de>, T: Deserialize<'de>, const N: usize>(
    d: D,
) -> Result<Option<[T; N]>, D::Error> {
    Exact::<T, N>::deserialize(d).map(|e| Some(e.0))
}

/// `Vec<[T; N]>` where every element has exactly N entries.
pub fn exact_each<'de, D: Deserializer<'de>, T: Deserialize<'de>, const N: usize>(
    d: D,
) -> Result<Vec<[T; N]>, D::Error> {
    Vec::<Exact<T, N>>::deserialize(d).map(|v| v.into_iter().map(|e| e.0).collect())
}

#[cfg(test)]
mod tests {
    use serde::Deserialize;

    #[derive(Debug, Deserialize)]
    struct Doc {
        #[serde(deserialize_with = "super::exact")]
        p: [f64; 2],
        #[serde(default, deserialize_with = "super::exact_option")]
        q: Option<[f64; 3]>,
        #[serde(default, deserialize_with = "super::exact_each")]
        r: Vec<[f64; 2]>,
    }

    fn parse(text: &str) -> Result<Doc, String> {
        toml::from_str(text).map_err(|e| e.message().to_string())
    }

    #[test]
    fn only_the_exact_length_is_accepted() {
        let d = parse("p = [1.0, 2.0]\nq = [1, 2, 3]\nr = [[1, 2], [3, 4]]").unwrap();
        assert_eq!(d.p, [1.0, 2.0]);
        assert_eq!(d.q, Some([1.0, 2.0, 3.0]));
        assert_eq!(d.r, vec![[1.0, 2.0], [3.0, 4.0]]);
        let d = parse("p = [1.0, 2.0]").unwrap();
        assert_eq!((d.q, d.r.len()), (None, 0));
        for (text, found) in [
            ("p = [1.0, 2.0, 3.0]", "found more"),
            ("p = [1.0]", "found 1"),
            ("p = [1.0, 2.0]\nq = [1, 2, 3, 4]", "found more"),
            ("p = [1.0, 2.0]\nr = [[1, 2], [3, 4, 5]]", "found more"),
            ("p = [1.0, 2.0]\nr = [[1, 2], [3]]", "found 1"),
        ] {
            let e = parse(text).unwrap_err();
            assert!(e.contains("exactly") && e.contains(found), "{text}: {e}");
        }
    }
}

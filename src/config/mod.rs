//! Configuration as data, below everything else in the package: what every input file, option
//! and override is made of before it becomes a domain type.
//!
//! - [`key_path`]: [`KeyPath`], the one name of a value (`uavs[0].camera.distortion`);
//! - [`source`]: reading input files safely, quoting input, byte offsets as lines and columns;
//! - [`document`]: a TOML [`Document`] edited by [`Override`]s and parsed into a spec type, every
//!   error located where its value came from;
//! - [`error`]: [`Invalid`] (a value refused at a key) and [`ConfigError`] (the same, located);
//! - [`check`]: the range checks specs use as they convert into domain types.

pub mod check;
pub mod document;
pub mod error;
pub mod key_path;
pub mod source;

pub use document::{Document, Override};
pub use error::{Cause, ConfigError, Invalid, Origin};
pub use key_path::KeyPath;
pub use source::{ReadError, clip};

use std::path::Path;

/// Largest scenario, scene, study or results file read (bytes).
pub const MAX_CONFIG_BYTES: u64 = 1 << 20;

/// Reads a configuration file as text (a regular UTF-8 file of at most `limit` bytes); a
/// non-UTF-8 file is located at its first bad byte.
pub fn read_file(path: &Path, limit: u64) -> Result<String, ConfigError> {
    let file = clip(&path.display().to_string());
    source::read_text(path, limit).map_err(|source| match source {
        ReadError::NotUtf8 { line, column } => ConfigError::At {
            at: Origin::File { file, line, column },
            key: KeyPath::root(),
            problem: "not UTF-8 text (the first invalid byte is here)".into(),
            cause: None,
        },
        source => ConfigError::Read { file, source },
    })
}

/// Reads and parses a configuration file (at most [`MAX_CONFIG_BYTES`]).
pub fn read_document(path: &Path) -> Result<Document, ConfigError> {
    let text = read_file(path, MAX_CONFIG_BYTES)?;
    Document::parse(&clip(&path.display().to_string()), &text)
}

/// A name of a library enum (`dg2`, `line_of_sight`, `cv`…) as files spell it: the same words
/// the enum's serde form uses, so the command line, Python and files agree. An unknown name is
/// refused with the valid ones, nearest first.
pub fn parse_name<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, String> {
    use serde::de::IntoDeserializer;
    let de: serde::de::value::StrDeserializer<'_, serde::de::value::Error> =
        text.trim().into_deserializer();
    T::deserialize(de).map_err(|e| document::explain(&e.to_string()))
}

/// The keys a struct spec `T` accepts, as its derived `Deserialize` lists them (every field,
/// whether or not it is ever written out): asked of the derive itself, so it cannot drift from
/// the struct.
pub fn fields_of<T: serde::de::DeserializeOwned>() -> &'static [&'static str] {
    let probe = FieldProbe::default();
    let _ = T::deserialize(&probe);
    probe.fields.get()
}

/// A deserializer that records the field list a struct asks for and refuses everything.
#[derive(Default)]
struct FieldProbe {
    fields: std::cell::Cell<&'static [&'static str]>,
}

impl<'de> serde::Deserializer<'de> for &FieldProbe {
    type Error = serde::de::value::Error;

    fn deserialize_any<V: serde::de::Visitor<'de>>(self, _: V) -> Result<V::Value, Self::Error> {
        Err(serde::de::Error::custom("a field probe holds no value"))
    }

    fn deserialize_struct<V: serde::de::Visitor<'de>>(
        self,
        _name: &'static str,
        fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, Self::Error> {
        self.fields.set(fields);
        self.deserialize_any(visitor)
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf
        option unit unit_struct newtype_struct seq tuple tuple_struct map enum identifier
        ignored_any
    }
}

#[cfg(test)]
mod tests {
    #[derive(serde::Deserialize)]
    #[allow(dead_code)]
    struct Spec {
        a: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        b: Option<u32>,
    }

    #[test]
    fn the_fields_of_a_spec_come_from_its_derive() {
        assert_eq!(super::fields_of::<Spec>(), ["a", "b"]);
    }
}

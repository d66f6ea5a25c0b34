//! Tables taken as tables only. Serde's derived `Deserialize` for a struct also accepts an
//! array of its values in field order: `vehicle = [0.05, 0.02, 20.0, 1.0, 5.0]` would be a
//! mission's vehicle, and `rewards = [1, -1, -1, -1]` its rewards. No file format here
//! documents that form, the order is the source's, and a value that lands on the key beside
//! the one meant can pass every range check (a decision period of 1 s and a surge of 20 m/s
//! are both valid). So the tables of the mission file and of the SITL's parameter files are
//! read through [`table`] and its kin: a table written as a `[table]`, an inline `{ ... }` or
//! dotted keys, never as an array, which gets "invalid type: sequence, expected <the table>"
//! at the array. (Found by the `mission` fuzz target's seeds: `docs/reliability.md`,
//! "Fuzzing and CI".)

use serde::de::value::MapAccessDeserializer;
use serde::de::{DeserializeOwned, MapAccess, Visitor};
use serde::{Deserialize, Deserializer};
use std::fmt;
use std::marker::PhantomData;

/// A struct that a file writes as a table.
pub trait Table: DeserializeOwned {
    /// What the error says was expected when the value is not a table.
    const EXPECTING: &'static str;
}

/// `impl Table for T { const EXPECTING: &str = "..."; }` for each `T => "...",`: beside the
/// structs of a file, what its errors say each table is.
#[macro_export]
macro_rules! impl_table {
    ($($table:ty => $what:literal,)*) => {
        $(impl $crate::table_only::Table for $table {
            const EXPECTING: &'static str = $what;
        })*
    };
}

/// Accepts a map only; hands it to `T`'s derived visitor.
struct MapOnly<T>(PhantomData<T>);

impl<'de, T: Table> Visitor<'de> for MapOnly<T> {
    type Value = T;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str(T::EXPECTING)
    }

    fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<T, A::Error> {
        T::deserialize(MapAccessDeserializer::new(map))
    }
}

/// A `T` that was written as a table: the element type of [`tables`] and [`option_tables`].
struct Only<T>(T);

impl<'de, T: Table> Deserialize<'de> for Only<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        table(d).map(Only)
    }
}

/// `#[serde(deserialize_with = "table")]`: a `T` from a table, never from an array.
pub fn table<'de, D: Deserializer<'de>, T: Table>(d: D) -> Result<T, D::Error> {
    d.deserialize_map(MapOnly(PhantomData))
}

/// An optional table (with `#[serde(default)]`, absent is `None`).
pub fn option_table<'de, D: Deserializer<'de>, T: Table>(d: D) -> Result<Option<T>, D::Error> {
    Ok(Option::<Only<T>>::deserialize(d)?.map(|t| t.0))
}

/// An array of tables (`[[starts]]` or `starts = [{ ... }]`), each a table.
pub fn tables<'de, D: Deserializer<'de>, T: Table>(d: D) -> Result<Vec<T>, D::Error> {
    Ok(Vec::<Only<T>>::deserialize(d)?
        .into_iter()
        .map(|t| t.0)
        .collect())
}

/// An optional array of tables.
pub fn option_tables<'de, D: Deserializer<'de>, T: Table>(
    d: D,
) -> Result<Option<Vec<T>>, D::Error> {
    Ok(Option::<Vec<Only<T>>>::deserialize(d)?.map(|v| v.into_iter().map(|t| t.0).collect()))
}

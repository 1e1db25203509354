//! Non-finite numbers in JSON: serde_json writes a NaN or infinite `f64` as
//! `null` (JSON has no NaN), so a field that may hold one reads `null` back
//! as NaN with these (`#[serde(deserialize_with = …)]`).

use serde::{Deserialize, Deserializer};

/// An `f64`, `null` read as NaN.
pub fn f64_or_nan<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// A list of `f64`, each `null` read as NaN.
pub fn vec_or_nan<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    Ok(Vec::<Option<f64>>::deserialize(d)?
        .into_iter()
        .map(|x| x.unwrap_or(f64::NAN))
        .collect())
}

/// An optional pair of `f64`, `null` members read as NaN.
pub fn pair_or_nan<'de, D: Deserializer<'de>>(d: D) -> Result<Option<(f64, f64)>, D::Error> {
    Ok(Option::<(Option<f64>, Option<f64>)>::deserialize(d)?
        .map(|(a, b)| (a.unwrap_or(f64::NAN), b.unwrap_or(f64::NAN))))
}

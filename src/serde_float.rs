//! JSON has no infinity or NaN: serde_json writes both as `null`. The fields that may hold them
//! (J of a design whose every realisation failed, the gain against it, a NaN check) read a
//! `null` back as the value it was written from, declared at the field itself.

use serde::{Deserialize, Deserializer};

/// `null` reads as +inf (a J, or a best or mean cost, with nothing finite behind it).
pub fn inf_if_null<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::INFINITY))
}

/// Each `null` of a list reads as +inf (the objectives of a failed design).
pub fn infs_if_null<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    Ok(Vec::<Option<f64>>::deserialize(d)?
        .into_iter()
        .map(|x| x.unwrap_or(f64::INFINITY))
        .collect())
}

/// `null` reads as NaN (a ratio of non-finite values).
pub fn nan_if_null<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

#[cfg(test)]
mod tests {
    #[derive(serde::Serialize, serde::Deserialize)]
    struct Costs {
        #[serde(deserialize_with = "super::inf_if_null")]
        best: f64,
        #[serde(deserialize_with = "super::nan_if_null")]
        gain: f64,
    }

    #[test]
    fn non_finite_values_survive_a_round_trip() {
        let text = serde_json::to_string(&Costs {
            best: f64::INFINITY,
            gain: f64::NAN,
        })
        .unwrap();
        assert_eq!(text, r#"{"best":null,"gain":null}"#);
        let back: Costs = serde_json::from_str(&text).unwrap();
        assert_eq!(back.best, f64::INFINITY);
        assert!(back.gain.is_nan());
        let finite: Costs = serde_json::from_str(r#"{"best":2.5,"gain":-1}"#).unwrap();
        assert_eq!((finite.best, finite.gain), (2.5, -1.0));
    }
}

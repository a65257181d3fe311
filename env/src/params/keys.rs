//! The key names of the configuration, derived from the structs themselves: the sections are
//! the fields of [`Params`], the keys of a section the fields of its struct, in declaration
//! order, the optional ones included. A field added to a struct is a key at once.
//!
//! The names come from serde: `#[derive(Deserialize)]` hands a struct's field list to
//! `Deserializer::deserialize_struct`, which [`FieldNames`] records without deserializing
//! anything.

use super::{
    ControlParams, GuidewayParams, IrregularityParams, Params, SolverParams, TrainParams,
    VehicleParams,
};
use serde::de::{self, DeserializeOwned, Visitor};
use std::sync::LazyLock;

/// Keys allowed in each section (the optional ones included), sections in the order of
/// [`Params`], keys in the order of their struct.
pub static SECTION_KEYS: LazyLock<Vec<(&'static str, &'static [&'static str])>> =
    LazyLock::new(|| {
        let sections = field_names::<Params>();
        let keys = [
            field_names::<GuidewayParams>(),
            field_names::<VehicleParams>(),
            field_names::<TrainParams>(),
            field_names::<ControlParams>(),
            field_names::<IrregularityParams>(),
            field_names::<SolverParams>(),
        ];
        assert_eq!(sections.len(), keys.len(), "one key list per section");
        sections.iter().copied().zip(keys).collect()
    });

/// The field names of the struct `T` as serde reads them, in declaration order (empty for a type
/// that is not a struct): a configuration section's keys, a result row's CSV header.
pub fn field_names<T: DeserializeOwned>() -> &'static [&'static str] {
    let mut names = FieldNames(&[]);
    // The deserializer always fails: it stops at the field list.
    let _ = T::deserialize(&mut names);
    names.0
}

/// A deserializer that records the field list of the struct asked for and fails.
struct FieldNames(&'static [&'static str]);

impl<'de> de::Deserializer<'de> for &mut FieldNames {
    type Error = de::value::Error;

    fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Self::Error> {
        Err(de::Error::custom("not a struct"))
    }

    fn deserialize_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        fields: &'static [&'static str],
        _: V,
    ) -> Result<V::Value, Self::Error> {
        self.0 = fields;
        Err(de::Error::custom("field names recorded"))
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf
        option unit unit_struct newtype_struct seq tuple tuple_struct map enum identifier
        ignored_any
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The derived keys are exactly those a configuration serializes to once every optional
    /// key is set, section by section, in the order of the structs.
    #[test]
    fn keys_are_the_serialized_fields() {
        let mut p = Params::resonance();
        (p.control.kp, p.vehicle.p0, p.solver.t_end) = (Some(0.2), Some(1e5), Some(1.0));
        (p.guideway.spans, p.guideway.settlement_sd) = (2, 1e-3);
        p.guideway.settlement = vec![1e-3];
        (p.guideway.support, p.guideway.bearing_stiffness) = (super::super::Support::Elastic, 1e9);
        (p.irregularity.span_scale, p.irregularity.quality_change) = (vec![1.0, 0.1], 0.5);
        p.control.roughness_window = 50.0;
        let toml::Value::Table(table) = toml::Value::try_from(&p).unwrap() else {
            panic!("a table");
        };
        assert_eq!(SECTION_KEYS.len(), table.len());
        for (section, keys) in SECTION_KEYS.iter() {
            let mut serialized: Vec<&str> = table[*section]
                .as_table()
                .unwrap()
                .keys()
                .map(String::as_str)
                .collect();
            let mut derived = keys.to_vec();
            serialized.sort();
            derived.sort();
            assert_eq!(derived, serialized, "[{section}]");
        }
        assert_eq!(SECTION_KEYS[0].1[..2], ["length", "ei"]);
    }
}

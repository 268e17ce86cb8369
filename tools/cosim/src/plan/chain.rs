//! The way of a value from where it starts to the variable it reaches, compiled into one map:
//! the unit conversions between connectors of different units and the SSP transformations of
//! every connection (or parameter mapping) on the way, composed in the order of flow. Unit
//! conversion comes before a connection's own LinearTransformation (SSP 1.0, `ssc`).

use fmi_import::Fmu;
use fmi_import::description::Type;
use fmi_import::text::cap;
use model_description::units::BaseUnit;

use super::Scalar;
use crate::ssp::{Hop, System, Transformation};

/// What a run does to a value between its source and its destination.
#[derive(Debug, Clone, PartialEq)]
pub enum Transform {
    /// `factor * x + offset` (Reals).
    Linear {
        /// The composed factor.
        factor: f64,
        /// The composed offset.
        offset: f64,
    },
    /// A table of (source, destination) values, sorted by source; others pass unchanged
    /// (Integers and Enumerations).
    Table(Vec<(i32, i32)>),
    /// The images of `false` and `true`.
    Boolean([bool; 2]),
}

impl Transform {
    /// A Real through it.
    #[inline]
    pub fn real(&self, x: f64) -> f64 {
        match self {
            Transform::Linear { factor, offset } => factor * x + offset,
            _ => x,
        }
    }

    /// An Integer (or Enumeration value) through it.
    #[inline]
    pub fn integer(&self, x: i32) -> i32 {
        match self {
            Transform::Table(table) => table
                .binary_search_by_key(&x, |(s, _)| *s)
                .map_or(x, |i| table[i].1),
            _ => x,
        }
    }

    /// A Boolean through it.
    #[inline]
    pub fn boolean(&self, x: bool) -> bool {
        match self {
            Transform::Boolean(images) => images[usize::from(x)],
            _ => x,
        }
    }

    /// A setter's value through it.
    pub fn scalar(&self, value: Scalar) -> Scalar {
        match value {
            Scalar::Real(x) => Scalar::Real(self.real(x)),
            Scalar::Integer(i) => Scalar::Integer(self.integer(i)),
            Scalar::Boolean(b) => Scalar::Boolean(self.boolean(b)),
            s @ Scalar::String(_) => s,
        }
    }
}

/// One end of the way: the unit and type of the variable (or connector) there.
pub struct End<'a> {
    /// Its unit: the connector's declared one, else its variable's.
    pub unit: Option<&'a str>,
    /// Its FMI type.
    pub kind: Type,
    /// Its enumeration items (name, value), when it is an Enumeration of a known type.
    pub items: Option<&'a [(String, i32)]>,
}

/// Where unit names are defined: the SSD (and `.ssv` files) first, then the FMUs.
pub struct Units<'a> {
    /// The system, with the units its files define.
    pub system: &'a System,
    /// Its FMUs, whose `UnitDefinitions` define the rest.
    pub fmus: &'a [std::sync::Arc<Fmu>],
}

impl Units<'_> {
    fn base(&self, name: &str) -> Option<BaseUnit> {
        if let Some(unit) = self.system.unit(name) {
            return unit.base;
        }
        self.fmus
            .iter()
            .find_map(|f| f.description().unit(name))
            .and_then(|u| u.base)
    }

    /// `(a, b)` converting a value in `from` to one in `to` (`a * x + b`).
    fn conversion(&self, from: &str, to: &str) -> Result<(f64, f64), String> {
        let defined = |name: &str| {
            self.base(name).ok_or_else(|| {
                format!(
                    "cannot convert `{}` to `{}`: `{}` has no definition (no ssd:Units entry and no <Unit> in the FMUs' UnitDefinitions); define it, or set suppressUnitConversion=\"true\" on the connection",
                    cap(from),
                    cap(to),
                    cap(name)
                )
            })
        };
        let (a, b) = (defined(from)?, defined(to)?);
        a.conversion_to(&b).ok_or_else(|| {
            format!(
                "`{}` ({}) and `{}` ({}) are units of different dimensions",
                cap(from),
                a.dimension(),
                cap(to),
                b.dimension()
            )
        })
    }
}

/// The one map a value goes through from `from`, along `hops`, to `to` (`None`: unchanged).
pub fn compile(
    units: &Units<'_>,
    from: &End<'_>,
    hops: &[Hop],
    to: &End<'_>,
) -> Result<Option<Transform>, String> {
    let wrong = |t: &Transformation, hop: &Hop| {
        Err(format!(
            "{}: a {} on {} value, which SSP defines only for {}",
            hop.at,
            t.element(),
            article(to.kind),
            match t {
                Transformation::Linear { .. } => "Reals",
                Transformation::Boolean(_) => "Booleans",
                Transformation::Integer(_) => "Integers and Enumerations",
                Transformation::Enumeration(_) => "Enumerations",
            }
        ))
    };
    match to.kind {
        Type::Real => {
            let (mut factor, mut offset) = (1.0, 0.0);
            let mut unit = from.unit;
            for (i, hop) in hops.iter().enumerate() {
                let arriving = hop
                    .unit
                    .as_deref()
                    .or(if i + 1 == hops.len() { to.unit } else { None });
                if !hop.suppress_unit_conversion
                    && let (Some(u), Some(v)) = (unit, arriving)
                    && u != v
                {
                    let (a, b) = units.conversion(u, v).map_err(|e| format!("{}: {e}", hop.at))?;
                    (factor, offset) = (a * factor, a * offset + b);
                }
                match &hop.transformation {
                    None => {}
                    Some(Transformation::Linear { factor: f, offset: o }) => {
                        (factor, offset) = (f * factor, f * offset + o);
                    }
                    Some(t) => return wrong(t, hop),
                }
                unit = arriving.or(unit);
            }
            Ok((factor != 1.0 || offset != 0.0).then_some(Transform::Linear { factor, offset }))
        }
        Type::Boolean => {
            let mut images = [false, true];
            for hop in hops {
                match &hop.transformation {
                    None => {}
                    Some(t @ Transformation::Boolean(_)) => images = images.map(|b| t.boolean(b)),
                    Some(t) => return wrong(t, hop),
                }
            }
            Ok((images != [false, true]).then_some(Transform::Boolean(images)))
        }
        Type::Integer | Type::Enumeration => {
            let by_name = hops
                .iter()
                .any(|h| matches!(h.transformation, Some(Transformation::Enumeration(_))));
            let mut table: Vec<(i32, i32)> = if by_name {
                enumeration_table(from, hops, to)?
            } else {
                let mut keys: Vec<i64> = Vec::new();
                for hop in hops {
                    match &hop.transformation {
                        None => {}
                        Some(Transformation::Integer(m)) => keys.extend(m.iter().map(|(s, _)| *s)),
                        Some(t) => return wrong(t, hop),
                    }
                }
                keys.sort_unstable();
                keys.dedup();
                let mut table = Vec::new();
                for key in keys {
                    let image = hops
                        .iter()
                        .filter_map(|h| h.transformation.as_ref())
                        .fold(key, |x, t| t.integer(x));
                    let (Ok(k), Ok(v)) = (i32::try_from(key), i32::try_from(image)) else {
                        return Err(format!(
                            "an IntegerMappingTransformation maps {key} to {image}, outside the range of an FMI 2.0 Integer"
                        ));
                    };
                    table.push((k, v));
                }
                table
            };
            table.retain(|(s, t)| s != t);
            table.sort_unstable();
            Ok((!table.is_empty()).then_some(Transform::Table(table)))
        }
        Type::String => match hops.iter().find(|h| h.transformation.is_some()) {
            Some(hop) => wrong(
                hop.transformation
                    .as_ref()
                    .unwrap_or(&Transformation::Integer(Vec::new())),
                hop,
            ),
            None => Ok(None),
        },
    }
}

/// Every item of `from`'s enumeration mapped by name along `hops` to the item of `to`'s.
fn enumeration_table(from: &End<'_>, hops: &[Hop], to: &End<'_>) -> Result<Vec<(i32, i32)>, String> {
    let at = hops.first().map_or("", |h| h.at.as_str());
    let (Some(source), Some(target)) = (from.items, to.items) else {
        return Err(format!(
            "{at}: an EnumerationMappingTransformation maps item names, but an end of the connection has no enumeration type with items"
        ));
    };
    let mut table = Vec::new();
    for (name, value) in source {
        let mut mapped = name.as_str();
        for hop in hops {
            match &hop.transformation {
                None => {}
                Some(t @ Transformation::Enumeration(_)) => mapped = t.item(mapped),
                Some(t) => {
                    return Err(format!(
                        "{}: a {} beside an EnumerationMappingTransformation on one way; map the items by name only",
                        hop.at,
                        t.element()
                    ));
                }
            }
        }
        let image = target.iter().find(|(n, _)| n == mapped).ok_or_else(|| {
            format!(
                "{at}: the EnumerationMappingTransformation takes item `{}` to `{}`, which the destination's enumeration does not have",
                cap(name),
                cap(mapped)
            )
        })?;
        table.push((*value, image.1));
    }
    Ok(table)
}

fn article(t: Type) -> &'static str {
    match t {
        Type::Real => "a Real",
        Type::Integer => "an Integer",
        Type::Enumeration => "an Enumeration",
        Type::Boolean => "a Boolean",
        Type::String => "a String",
    }
}

//! Units as FMI 2.0 (`<UnitDefinitions>`) and SSP 1.0 (`<ssc:Units>`) both define them: a name
//! and a `BaseUnit` of SI exponents with a factor and an offset, `SI = factor * value + offset`.

use crate::xml::Element;
use crate::{Error, text};

/// The SI base units (and `rad`) a `BaseUnit` raises to integer exponents, in attribute names.
pub const BASE_UNITS: [&str; 8] = ["kg", "m", "s", "A", "K", "mol", "cd", "rad"];

/// A `<BaseUnit>`: exponents of [`BASE_UNITS`], and `SI = factor * value + offset`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseUnit {
    /// The exponent of each of [`BASE_UNITS`].
    pub exponents: [i32; 8],
    /// `factor` (default 1).
    pub factor: f64,
    /// `offset` (default 0).
    pub offset: f64,
}

/// A named unit; `base` is `None` when its definition gives no `<BaseUnit>`.
#[derive(Debug, Clone, PartialEq)]
pub struct Unit {
    /// `name`, as variables and connectors refer to it.
    pub name: String,
    /// Its `<BaseUnit>`, if given.
    pub base: Option<BaseUnit>,
}

impl BaseUnit {
    /// The dimension written out (`m.s-1`), for messages.
    pub fn dimension(&self) -> String {
        let parts: Vec<String> = BASE_UNITS
            .iter()
            .zip(self.exponents)
            .filter(|(_, e)| *e != 0)
            .map(|(name, e)| {
                if e == 1 {
                    name.to_string()
                } else {
                    format!("{name}{e}")
                }
            })
            .collect();
        if parts.is_empty() {
            "1".into()
        } else {
            parts.join(".")
        }
    }

    /// The conversion of a value in this unit to one in `to`: `(a, b)` with `to = a * x + b`,
    /// or `None` when the dimensions differ.
    pub fn conversion_to(&self, to: &BaseUnit) -> Option<(f64, f64)> {
        (self.exponents == to.exponents)
            .then(|| (self.factor / to.factor, (self.offset - to.offset) / to.factor))
    }
}

/// Reads a `<Unit name=...><BaseUnit .../></Unit>` element (FMI and SSP write it alike).
pub fn parse_unit(unit: &Element) -> Result<Unit, Error> {
    let name = unit.required("name")?.to_string();
    let base = match unit.child("BaseUnit") {
        None => None,
        Some(b) => {
            let mut exponents = [0; 8];
            for (slot, key) in exponents.iter_mut().zip(BASE_UNITS) {
                if let Some(text) = b.attr(key) {
                    *slot = text.trim().parse().map_err(|_| {
                        Error::at(
                            b.line,
                            format!(
                                "unit `{}`: exponent {key}=`{}` is not an integer",
                                text::cap(&name),
                                text::cap(text)
                            ),
                        )
                    })?;
                }
            }
            let number = |key: &str, default: f64| -> Result<f64, Error> {
                match b.attr(key) {
                    None => Ok(default),
                    Some(text) => text
                        .trim()
                        .parse::<f64>()
                        .ok()
                        .filter(|x| x.is_finite() && (key != "factor" || *x != 0.0))
                        .ok_or_else(|| {
                            Error::at(
                                b.line,
                                format!(
                                    "unit `{}`: {key}=`{}` is not a finite number{}",
                                    text::cap(&name),
                                    text::cap(text),
                                    if key == "factor" { " other than 0" } else { "" }
                                ),
                            )
                        }),
                }
            };
            Some(BaseUnit {
                exponents,
                factor: number("factor", 1.0)?,
                offset: number("offset", 0.0)?,
            })
        }
    };
    Ok(Unit { name, base })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit(xml: &str) -> Unit {
        parse_unit(&crate::xml::parse(xml).unwrap()).unwrap()
    }

    #[test]
    fn conversions_follow_factor_and_offset() {
        let mm_s = unit(r#"<Unit name="mm/s"><BaseUnit m="1" s="-1" factor="0.001"/></Unit>"#);
        let m_s = unit(r#"<Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>"#);
        let deg_c = unit(r#"<Unit name="degC"><BaseUnit K="1" offset="273.15"/></Unit>"#);
        let k = unit(r#"<Unit name="K"><BaseUnit K="1"/></Unit>"#);
        let (a, b) = mm_s.base.unwrap().conversion_to(&m_s.base.unwrap()).unwrap();
        assert_eq!((a * 5.0 + b), 0.005);
        let (a, b) = deg_c.base.unwrap().conversion_to(&k.base.unwrap()).unwrap();
        assert_eq!(a * 20.0 + b, 293.15);
        assert_eq!(m_s.base.unwrap().conversion_to(&k.base.unwrap()), None);
        assert_eq!(m_s.base.unwrap().dimension(), "m.s-1");
    }

    #[test]
    fn a_zero_factor_or_a_bad_exponent_is_refused_naming_the_unit() {
        let bad = |xml: &str| parse_unit(&crate::xml::parse(xml).unwrap()).unwrap_err().message;
        assert!(bad(r#"<Unit name="u"><BaseUnit factor="0"/></Unit>"#).contains("other than 0"));
        assert!(bad(r#"<Unit name="u"><BaseUnit m="x"/></Unit>"#).contains("`u`: exponent m"));
    }
}

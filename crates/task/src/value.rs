//! Typed access to the spanned TOML tree (`toml::de::DeTable`), producing
//! [`Diagnostic`]s with spans and field paths. Nothing here indexes or
//! unwraps input-derived data.

use std::ops::Range;

use toml::Spanned;
use toml::de::{DeString, DeTable, DeValue};

use crate::error::{Ctx, Diagnostic};

pub(crate) type R<T> = Result<T, Box<Diagnostic>>;
pub(crate) type SValue<'i> = Spanned<DeValue<'i>>;

/// `prefix.key`, or `key` at the root.
pub(crate) fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_owned()
    } else {
        format!("{prefix}.{key}")
    }
}

/// `one of "a", "b", "c"`.
pub(crate) fn one_of(options: &[&str]) -> String {
    let list = options
        .iter()
        .map(|o| format!("\"{o}\""))
        .collect::<Vec<_>>()
        .join(", ");
    format!("one of {list}")
}

/// Short human description of a TOML value for "found ..." messages.
pub(crate) fn describe(v: &DeValue<'_>) -> String {
    match v {
        DeValue::String(s) => format!("string {}", quote(s)),
        DeValue::Integer(i) => format!("integer {i}"),
        DeValue::Float(f) => format!("float {f}"),
        DeValue::Boolean(b) => format!("boolean {b}"),
        DeValue::Datetime(d) => format!("datetime {d}"),
        DeValue::Array(a) => format!("array of {} element(s)", a.len()),
        DeValue::Table(_) => "table".to_owned(),
    }
}

/// Debug-quoted, truncated to keep messages short.
pub(crate) fn quote(s: &str) -> String {
    const MAX: usize = 40;
    if s.chars().count() > MAX {
        let head: String = s.chars().take(MAX).collect();
        format!("{:?}...", head)
    } else {
        format!("{s:?}")
    }
}

pub(crate) fn wrong_type(
    ctx: &Ctx<'_>,
    field: &str,
    v: &SValue<'_>,
    allowed: String,
) -> Box<Diagnostic> {
    ctx.diag(
        v.span(),
        field,
        format!("wrong type: found {}", describe(v.get_ref())),
        Some(allowed),
    )
}

/// Numeric constraint for a float field.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Check {
    /// Any finite number.
    Finite,
    /// Finite and > 0.
    Positive,
    /// In [0, 1].
    Unit,
    /// In (0, max].
    PositiveAtMost(f64),
    /// In [lo, hi].
    InRange(f64, f64),
}

impl Check {
    pub(crate) fn ok(self, x: f64) -> bool {
        x.is_finite()
            && match self {
                Check::Finite => true,
                Check::Positive => x > 0.0,
                Check::Unit => (0.0..=1.0).contains(&x),
                Check::PositiveAtMost(max) => x > 0.0 && x <= max,
                Check::InRange(lo, hi) => (lo..=hi).contains(&x),
            }
    }

    pub(crate) fn describe(self) -> String {
        match self {
            Check::Finite => "a finite number".to_owned(),
            Check::Positive => "a finite number > 0".to_owned(),
            Check::Unit => "a number in [0, 1]".to_owned(),
            Check::PositiveAtMost(max) => format!("a number in (0, {max}]"),
            Check::InRange(lo, hi) => format!("a number in [{lo}, {hi}]"),
        }
    }
}

/// A number (integer or float) as f64, without range checks.
fn raw_f64(ctx: &Ctx<'_>, field: &str, v: &SValue<'_>, allowed: &str) -> R<f64> {
    match v.get_ref() {
        DeValue::Float(f) => f.as_str().parse::<f64>().map_err(|_| {
            ctx.diag(
                v.span(),
                field,
                format!("cannot read float {f}"),
                Some(allowed.to_owned()),
            )
        }),
        DeValue::Integer(i) => match i64::from_str_radix(i.as_str(), i.radix()) {
            Ok(x) => Ok(x as f64),
            Err(_) => Err(ctx.diag(
                v.span(),
                field,
                format!("integer {i} is out of range"),
                Some(allowed.to_owned()),
            )),
        },
        _ => Err(wrong_type(ctx, field, v, allowed.to_owned())),
    }
}

/// A number satisfying `check`; `allowed` overrides the description.
pub(crate) fn number_with(
    ctx: &Ctx<'_>,
    field: &str,
    v: &SValue<'_>,
    check: Check,
    allowed: Option<&str>,
) -> R<f64> {
    let desc = allowed.map_or_else(|| check.describe(), str::to_owned);
    let x = raw_f64(ctx, field, v, &desc)?;
    if check.ok(x) {
        Ok(x)
    } else {
        let what = if x.is_finite() {
            // 1e308 as 1e308, not as 309 digits.
            let shown = if x != 0.0 && !(1e-4..1e6).contains(&x.abs()) {
                format!("{x:e}")
            } else {
                x.to_string()
            };
            format!("value {shown} is out of range")
        } else {
            format!("value {x} is not a finite number")
        };
        Err(ctx.diag(v.span(), field, what, Some(desc)))
    }
}

pub(crate) fn number(ctx: &Ctx<'_>, field: &str, v: &SValue<'_>, check: Check) -> R<f64> {
    number_with(ctx, field, v, check, None)
}

/// A non-negative integer.
pub(crate) fn uint(ctx: &Ctx<'_>, field: &str, v: &SValue<'_>) -> R<u64> {
    // TOML's integers are 64-bit signed: a larger one is not a TOML integer.
    let allowed = "an integer in [0, 9223372036854775807]";
    match v.get_ref() {
        DeValue::Integer(i) => i64::from_str_radix(i.as_str(), i.radix())
            .ok()
            .and_then(|x| u64::try_from(x).ok())
            .ok_or_else(|| {
                ctx.diag(
                    v.span(),
                    field,
                    format!("integer {i} is out of range"),
                    Some(allowed.to_owned()),
                )
            }),
        _ => Err(wrong_type(ctx, field, v, allowed.to_owned())),
    }
}

/// A string.
pub(crate) fn string<'a>(
    ctx: &Ctx<'_>,
    field: &str,
    v: &'a SValue<'_>,
    allowed: &str,
) -> R<&'a str> {
    match v.get_ref() {
        DeValue::String(s) => Ok(s.as_ref()),
        _ => Err(wrong_type(ctx, field, v, allowed.to_owned())),
    }
}

/// A string that must be one of `options` (TOML spelling, value).
pub(crate) fn enum_value<T: Copy>(
    ctx: &Ctx<'_>,
    field: &str,
    v: &SValue<'_>,
    options: &[(&str, T)],
) -> R<T> {
    let names: Vec<&str> = options.iter().map(|(n, _)| *n).collect();
    let allowed = one_of(&names);
    let s = string(ctx, field, v, &allowed)?;
    options
        .iter()
        .find(|(n, _)| *n == s)
        .map(|(_, t)| *t)
        .ok_or_else(|| {
            ctx.diag(
                v.span(),
                field,
                format!("unknown value {}", quote(s)),
                Some(allowed),
            )
        })
}

/// An array of exactly `N` numbers each satisfying `check`.
/// `allowed` describes the whole array (e.g. `an array of 3 numbers [x, y, z]`).
pub(crate) fn numbers<const N: usize>(
    ctx: &Ctx<'_>,
    field: &str,
    v: &SValue<'_>,
    check: Check,
    allowed: &str,
) -> R<[f64; N]> {
    let DeValue::Array(arr) = v.get_ref() else {
        return Err(wrong_type(ctx, field, v, allowed.to_owned()));
    };
    if arr.len() != N {
        return Err(ctx.diag(
            v.span(),
            field,
            format!(
                "wrong array length: expected {N} elements, found {}",
                arr.len()
            ),
            Some(allowed.to_owned()),
        ));
    }
    let mut out = [0.0; N];
    for (slot, (i, e)) in out.iter_mut().zip(arr.iter().enumerate()) {
        let f = format!("{field}[{i}]");
        *slot = number(ctx, &f, e, check)?;
    }
    Ok(out)
}

/// A table being read: knows its span (header), field path and entries.
pub(crate) struct Table<'a, 'i> {
    pub(crate) span: Range<usize>,
    pub(crate) field: String,
    /// Entries in source order (by key position).
    entries: Vec<(&'a Spanned<DeString<'i>>, &'a SValue<'i>)>,
}

impl<'a, 'i> Table<'a, 'i> {
    pub(crate) fn from_table(span: Range<usize>, field: String, t: &'a DeTable<'i>) -> Self {
        let mut entries: Vec<_> = t.iter().collect();
        entries.sort_by_key(|(k, _)| k.span().start);
        Table {
            span,
            field,
            entries,
        }
    }

    /// `v` must be a table; `allowed` describes what was expected.
    pub(crate) fn from_value(
        ctx: &Ctx<'_>,
        field: String,
        v: &'a SValue<'i>,
        allowed: &str,
    ) -> R<Self> {
        match v.get_ref() {
            DeValue::Table(t) => Ok(Self::from_table(v.span(), field, t)),
            _ => Err(wrong_type(ctx, &field, v, allowed.to_owned())),
        }
    }

    pub(crate) fn get(&self, key: &str) -> Option<&'a SValue<'i>> {
        self.entries
            .iter()
            .find(|(k, _)| k.get_ref().as_ref() == key)
            .map(|(_, v)| *v)
    }

    /// Field path of `key` in this table.
    pub(crate) fn child(&self, key: &str) -> String {
        join(&self.field, key)
    }

    /// Reject the first key (in source order) not in `allowed`.
    /// `context` is appended to the message, e.g. `for kind "table"`.
    pub(crate) fn deny_unknown(
        &self,
        ctx: &Ctx<'_>,
        allowed: &[&str],
        context: Option<&str>,
    ) -> R<()> {
        for (k, _) in &self.entries {
            let key: &str = k.get_ref().as_ref();
            if !allowed.contains(&key) {
                let mut msg = format!("unknown key {}", quote(key));
                if let Some(c) = context {
                    msg.push(' ');
                    msg.push_str(c);
                }
                return Err(ctx.diag(k.span(), self.child(key), msg, Some(one_of(allowed))));
            }
        }
        Ok(())
    }

    /// "missing required key" diagnostic pointing at the table header.
    pub(crate) fn missing(&self, ctx: &Ctx<'_>, key: &str, allowed: String) -> Box<Diagnostic> {
        let where_ = if self.field.is_empty() {
            "the document".to_owned()
        } else {
            format!("table {}", self.field)
        };
        ctx.diag(
            self.span.clone(),
            self.child(key),
            format!("missing required key \"{key}\" in {where_}"),
            Some(allowed),
        )
    }

    /// Required value: `f(field, value)` or a "missing" diagnostic.
    pub(crate) fn req<T>(
        &self,
        ctx: &Ctx<'_>,
        key: &str,
        allowed: &str,
        f: impl FnOnce(&str, &'a SValue<'i>) -> R<T>,
    ) -> R<T> {
        match self.get(key) {
            Some(v) => f(&self.child(key), v),
            None => Err(self.missing(ctx, key, allowed.to_owned())),
        }
    }

    /// Optional value.
    pub(crate) fn opt<T>(
        &self,
        key: &str,
        f: impl FnOnce(&str, &'a SValue<'i>) -> R<T>,
    ) -> R<Option<T>> {
        match self.get(key) {
            Some(v) => f(&self.child(key), v).map(Some),
            None => Ok(None),
        }
    }
}

/// `v` must be an array whose elements are all tables (`[[key]]` or an
/// inline array of inline tables). Returns the element tables.
pub(crate) fn array_of_tables<'a, 'i>(
    ctx: &Ctx<'_>,
    field: &str,
    v: &'a SValue<'i>,
) -> R<Vec<Table<'a, 'i>>> {
    let allowed = format!("an array of tables ([[{field}]] sections)");
    let DeValue::Array(arr) = v.get_ref() else {
        return Err(wrong_type(ctx, field, v, allowed));
    };
    arr.iter()
        .enumerate()
        .map(|(i, e)| Table::from_value(ctx, format!("{field}[{i}]"), e, &allowed))
        .collect()
}

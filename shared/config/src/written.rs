//! The numbers of a section as the file wrote them — their spans and text — so that a breach
//! of the domain's rules (`stance_limits::Limit`, stated and checked in the domain crate, which
//! refuses a value built in code by the same rules) is reported at the field's line with the
//! value as written. Each section or table keeps one [`Written`], named by its prefix in the
//! file (`controller`, `sim.human`, `can.knee`, …). A section's numbers are checked after its
//! shape (types, lengths, choices), so of a file with several errors the shape's is reported
//! first, wherever it stands.

use core::ops::Range;

use stance_limits::{Limit, LimitError};
use toml::Spanned;

use crate::ConfigError;
use crate::source::Source;

/// The written numbers of one section or table.
pub(crate) struct Written {
    /// The section's or table's name in the file (`sim.terrains.sand`).
    prefix: String,
    entries: Vec<Entry>,
}

/// One field as written.
struct Entry {
    field: &'static str,
    span: Range<usize>,
    /// The value as the file wrote it.
    text: String,
    /// How many numbers, for a list.
    list: Option<usize>,
}

impl Written {
    /// No field written yet, in the section or table `prefix`.
    pub(crate) fn new(prefix: impl Into<String>) -> Self {
        Self {
            prefix: prefix.into(),
            entries: Vec::new(),
        }
    }

    /// The field's full name in the file.
    pub(crate) fn key(&self, field: &str) -> String {
        format!("{}.{field}", self.prefix)
    }

    /// A number: as written, or `default`.
    pub(crate) fn real(
        &mut self,
        v: &Option<Spanned<f64>>,
        field: &'static str,
        default: f64,
    ) -> f64 {
        match v {
            Some(s) => {
                self.push(field, s.span(), s.get_ref().to_string(), None);
                *s.get_ref()
            }
            None => default,
        }
    }

    /// A number that must be written.
    pub(crate) fn required_real(&mut self, v: &Spanned<f64>, field: &'static str) -> f64 {
        self.push(field, v.span(), v.get_ref().to_string(), None);
        *v.get_ref()
    }

    /// An integer that must fit `T` (a count): as written, or `default`; one that does not fit
    /// is refused with the field's limit.
    pub(crate) fn int<T: TryFrom<i64>>(
        &mut self,
        src: &Source<'_>,
        v: &Option<Spanned<i64>>,
        (field, limit): (&'static str, Limit),
        default: T,
    ) -> Result<T, ConfigError> {
        match v {
            Some(s) => self.required_int(src, s, (field, limit)),
            None => Ok(default),
        }
    }

    /// An integer that must be written and fit `T`.
    pub(crate) fn required_int<T: TryFrom<i64>>(
        &mut self,
        src: &Source<'_>,
        s: &Spanned<i64>,
        (field, limit): (&'static str, Limit),
    ) -> Result<T, ConfigError> {
        let x = *s.get_ref();
        self.push(field, s.span(), x.to_string(), None);
        T::try_from(x)
            .map_err(|_| src.error_at(s.span(), self.key(field), breach(&x.to_string(), &limit)))
    }

    /// [`Self::int`], held to `limit` at once (see [`Self::required_int_within`]).
    pub(crate) fn int_within<T: TryFrom<i64>>(
        &mut self,
        src: &Source<'_>,
        v: &Option<Spanned<i64>>,
        (field, limit): (&'static str, Limit),
        default: T,
    ) -> Result<T, ConfigError> {
        let x = self.int(src, v, (field, limit), default)?;
        v.as_ref()
            .map_or(Ok(()), |s| self.refuse_outside(src, s, (field, limit)))?;
        Ok(x)
    }

    /// [`Self::required_int`], held to `limit` at once: for a number the loader compares
    /// before the domain's check (a node id with the reply id and the other drive's), or that
    /// another field's limit follows from (the heartbeat, for its time-out).
    pub(crate) fn required_int_within<T: TryFrom<i64>>(
        &mut self,
        src: &Source<'_>,
        s: &Spanned<i64>,
        (field, limit): (&'static str, Limit),
    ) -> Result<T, ConfigError> {
        let x = self.required_int(src, s, (field, limit))?;
        self.refuse_outside(src, s, (field, limit))?;
        Ok(x)
    }

    /// The breach of `limit` by a written integer, at its line.
    fn refuse_outside(
        &self,
        src: &Source<'_>,
        s: &Spanned<i64>,
        (field, limit): (&'static str, Limit),
    ) -> Result<(), ConfigError> {
        if limit.allows(*s.get_ref() as f64) {
            Ok(())
        } else {
            Err(src.error_at(
                s.span(),
                self.key(field),
                breach(&s.get_ref().to_string(), &limit),
            ))
        }
    }

    /// `N` numbers: as written, or `default`; a list of another length is refused here.
    pub(crate) fn array<const N: usize>(
        &mut self,
        src: &Source<'_>,
        v: &Option<Spanned<Vec<f64>>>,
        (field, limit): (&'static str, Limit),
        default: [f64; N],
    ) -> Result<[f64; N], ConfigError> {
        let Some(s) = v else { return Ok(default) };
        let text = format!("{:?}", s.get_ref());
        if s.get_ref().len() != N {
            return Err(src.error_at(s.span(), self.key(field), list_breach(&text, N, &limit)));
        }
        self.push(field, s.span(), text, Some(N));
        Ok(core::array::from_fn(|i| s.get_ref()[i]))
    }

    /// Records a field read by its own rules (its span and text), for [`Self::report`].
    pub(crate) fn push(
        &mut self,
        field: &'static str,
        span: Range<usize>,
        text: String,
        list: Option<usize>,
    ) {
        self.entries.push(Entry {
            field,
            span,
            text,
            list,
        });
    }

    /// The span and text of a written field.
    pub(crate) fn written(&self, field: &str) -> Option<(Range<usize>, &str)> {
        self.entries
            .iter()
            .find(|w| w.field == field)
            .map(|w| (w.span.clone(), w.text.as_str()))
    }

    /// The error for a breach the domain's rules found.
    pub(crate) fn report(&self, src: &Source<'_>, e: LimitError) -> ConfigError {
        self.report_lists_as(src, e, list_breach)
    }

    /// [`Self::report`], with a section's own message for a list (`text`, its length, the
    /// limit of each element).
    pub(crate) fn report_lists_as(
        &self,
        src: &Source<'_>,
        e: LimitError,
        list_message: impl Fn(&str, usize, &Limit) -> String,
    ) -> ConfigError {
        let name = self.key(e.field);
        let Some(w) = self.entries.iter().find(|w| w.field == e.field) else {
            // A default breaching a rule (not expected): no line of its own.
            return src.error(
                name,
                format!("{} (default value)", breach(&e.value.to_string(), &e.limit)),
            );
        };
        let message = match w.list {
            Some(n) => list_message(&w.text, n, &e.limit),
            None => breach(&w.text, &e.limit),
        };
        src.error_at(w.span.clone(), name, message)
    }
}

/// A number (written as `text`) outside its limit: out of range of a plain range, else what
/// it must be.
pub(crate) fn breach(text: &str, limit: &Limit) -> String {
    if limit.is_closed_range() {
        format!("{text} is out of range: allowed {limit}")
    } else {
        format!("{text} is not allowed: must be {limit}")
    }
}

/// A list (written as `text`) of the wrong length or with an element outside its limit.
pub(crate) fn list_breach(text: &str, n: usize, limit: &Limit) -> String {
    let each = if limit.is_closed_range() {
        format!("in {}", limit.bounds())
    } else {
        limit.bounds()
    };
    format!(
        "{text} is not allowed: expected {n} numbers ({}), each {each}",
        limit.unit
    )
}

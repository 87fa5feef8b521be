//! Normative gait data: parsing the stride table from CSV text.
//!
//! Format (as in `config/gait/winter_gait_angles.csv`): `#` comment lines, a header naming
//! the columns `stride_percent`, `hip_deg`, `knee_deg`, `ankle_deg` (any order, extra
//! columns ignored), then one row per sample with stride percent strictly increasing.
//! Angles are read in degrees and stored in radians.

use thiserror::Error;

/// One stride of sagittal joint angles (rad) at stride percentages (heel strike = 0 %).
#[derive(Debug, Clone, PartialEq)]
pub struct GaitData {
    /// Stride percentage of each sample (%).
    pub percent: Vec<f64>,
    /// Hip flexion (rad), used as the thigh angle from vertical.
    pub hip: Vec<f64>,
    /// Knee flexion (rad).
    pub knee: Vec<f64>,
    /// Ankle dorsiflexion (rad).
    pub ankle: Vec<f64>,
}

/// Why the gait CSV could not be read.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CsvError {
    /// No header line.
    #[error(
        "gait CSV has no header line; expected one naming stride_percent, hip_deg, knee_deg, ankle_deg"
    )]
    NoHeader,
    /// A required column is missing.
    #[error(
        "gait CSV header lacks column `{0}`; required: stride_percent, hip_deg, knee_deg, ankle_deg"
    )]
    MissingColumn(&'static str),
    /// A row has too few fields.
    #[error("gait CSV line {line}: {got} fields, the header has {expected}")]
    FieldCount {
        /// 1-based line number.
        line: usize,
        /// Fields found.
        got: usize,
        /// Fields in the header.
        expected: usize,
    },
    /// A field is not a finite number.
    #[error("gait CSV line {line}, column `{column}`: `{text}` is not a finite number")]
    Number {
        /// 1-based line number.
        line: usize,
        /// Column name.
        column: &'static str,
        /// The field text.
        text: String,
    },
    /// Stride percent not strictly increasing or outside [0, 100].
    #[error(
        "gait CSV line {line}: stride_percent {value} must lie in [0, 100] and increase strictly"
    )]
    Percent {
        /// 1-based line number.
        line: usize,
        /// The value.
        value: f64,
    },
    /// Fewer than two data rows.
    #[error("gait CSV has {0} data rows; at least 2 are needed")]
    TooFewRows(usize),
}

const COLUMNS: [&str; 4] = ["stride_percent", "hip_deg", "knee_deg", "ankle_deg"];

/// Parses the stride table from CSV text.
pub fn parse_gait_csv(text: &str) -> Result<GaitData, CsvError> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let (_, header) = lines.next().ok_or(CsvError::NoHeader)?;
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let mut col = [0usize; 4];
    for (c, want) in col.iter_mut().zip(COLUMNS) {
        *c = names
            .iter()
            .position(|n| *n == want)
            .ok_or(CsvError::MissingColumn(want))?;
    }
    let mut data = GaitData {
        percent: vec![],
        hip: vec![],
        knee: vec![],
        ankle: vec![],
    };
    for (line, row) in lines {
        let fields: Vec<&str> = row.split(',').map(str::trim).collect();
        if fields.len() < names.len() {
            return Err(CsvError::FieldCount {
                line,
                got: fields.len(),
                expected: names.len(),
            });
        }
        let mut v = [0.0; 4];
        for ((slot, &c), column) in v.iter_mut().zip(&col).zip(COLUMNS) {
            let text = fields[c];
            *slot = text
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| CsvError::Number {
                    line,
                    column,
                    text: text.to_string(),
                })?;
        }
        let last = data.percent.last().copied();
        if !(0.0..=100.0).contains(&v[0]) || last.is_some_and(|p| v[0] <= p) {
            return Err(CsvError::Percent { line, value: v[0] });
        }
        data.percent.push(v[0]);
        data.hip.push(v[1].to_radians());
        data.knee.push(v[2].to_radians());
        data.ankle.push(v[3].to_radians());
    }
    if data.percent.len() < 2 {
        return Err(CsvError::TooFewRows(data.percent.len()));
    }
    Ok(data)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_columns_by_name_and_converts_to_radians() {
        let text = "# c\nknee_deg,stride_percent,ankle_deg,hip_deg\n10,0,0,90\n20,50,-45,0\n";
        let d = parse_gait_csv(text).unwrap();
        assert_eq!(d.percent, vec![0.0, 50.0]);
        assert!((d.hip[0] - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert!((d.ankle[1] + std::f64::consts::FRAC_PI_4).abs() < 1e-15);
        assert!((d.knee[1] - 20f64.to_radians()).abs() < 1e-15);
    }

    #[test]
    fn errors_name_the_line_and_column() {
        let h = "stride_percent,hip_deg,knee_deg,ankle_deg\n";
        assert_eq!(
            parse_gait_csv("stride_percent,hip_deg,knee_deg\n"),
            Err(CsvError::MissingColumn("ankle_deg"))
        );
        let e = parse_gait_csv(&format!("{h}0,1,x,3\n")).unwrap_err();
        assert!(e.to_string().contains("line 2, column `knee_deg`"), "{e}");
        let e = parse_gait_csv(&format!("{h}5,1,2,3\n5,1,2,3\n")).unwrap_err();
        assert_eq!(
            e,
            CsvError::Percent {
                line: 3,
                value: 5.0
            }
        );
        assert_eq!(
            parse_gait_csv(&format!("{h}0,1,2,3\n")),
            Err(CsvError::TooFewRows(1))
        );
        assert_eq!(parse_gait_csv("# only\n"), Err(CsvError::NoHeader));
    }
}

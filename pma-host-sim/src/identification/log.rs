//! A battery log: time, terminal voltage, current and SOC of one battery,
//! read from a CSV file (a `run --out` series or a bench log) and checked.
//!
//! Columns (the [`crate::report::series`] format): `time_s` (s, strictly
//! increasing), `battery{N}_voltage_v` (V, > 0), `battery{N}_current_a` (A,
//! **positive when discharging**, DESIGN §3) and `battery{N}_soc` (fraction
//! 0..=1). Other columns are ignored and the sample period is free (it need
//! not be constant). Every value must be a finite number; a log needs at
//! least [`MIN_ROWS`] rows.

use std::path::Path;

/// Fewest rows a log must have.
pub const MIN_ROWS: usize = 10;

/// Name of the time column.
pub const TIME_COLUMN: &str = "time_s";

/// A log that cannot be used: the file (or source), the column and the rule.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{source_name}: column `{column}`: {rule}")]
pub struct LogError {
    /// File name (or the name the caller gave the data).
    pub source_name: String,
    /// The column the rule is about.
    pub column: String,
    /// The rule broken, with the row where it applies.
    pub rule: String,
}

/// The checked log of one battery.
#[derive(Clone, Debug, PartialEq)]
pub struct BatteryLog {
    /// Where it came from (file name), for messages and reports.
    pub source_name: String,
    /// Battery index `N` of the columns read.
    pub battery: usize,
    /// Time, s, strictly increasing.
    pub time_s: Vec<f64>,
    /// Terminal voltage, V.
    pub voltage_v: Vec<f64>,
    /// Terminal current, A (+ discharging).
    pub current_a: Vec<f64>,
    /// State of charge, fraction.
    pub soc: Vec<f64>,
}

/// Where a value sits, for messages: a CSV line (header = line 1) or an index.
#[derive(Clone, Copy)]
enum Rows {
    CsvLines,
    Indices,
}

impl Rows {
    fn at(self, k: usize) -> String {
        match self {
            Rows::CsvLines => format!("line {}", k + 2),
            Rows::Indices => format!("row {k}"),
        }
    }
}

impl BatteryLog {
    /// The four column names of battery `battery`: `[time, voltage, current, SOC]`.
    pub fn columns(battery: usize) -> [String; 4] {
        let [v, i, s] = crate::report::series::battery_columns(battery);
        [TIME_COLUMN.to_string(), v, i, s]
    }

    /// Reads battery `battery`'s columns from a CSV file.
    ///
    /// # Errors
    /// An unreadable file, a missing column, a value that is not a finite
    /// number, time not increasing, SOC outside 0..=1, voltage not positive,
    /// fewer than [`MIN_ROWS`] rows; the message names the file and the column.
    pub fn read_csv(path: &Path, battery: usize) -> Result<BatteryLog, LogError> {
        let name = path.display().to_string();
        let file = std::fs::File::open(path).map_err(|e| LogError {
            source_name: name.clone(),
            column: TIME_COLUMN.into(),
            rule: format!("cannot read the file: {e}"),
        })?;
        Self::from_reader(file, &name, battery)
    }

    /// [`BatteryLog::read_csv`] from any reader; `source_name` names it in errors.
    ///
    /// # Errors
    /// As [`BatteryLog::read_csv`].
    pub fn from_reader<R: std::io::Read>(
        reader: R,
        source_name: &str,
        battery: usize,
    ) -> Result<BatteryLog, LogError> {
        let err = |column: &str, rule: String| LogError {
            source_name: source_name.to_string(),
            column: column.to_string(),
            rule,
        };
        let mut r = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .flexible(true)
            .from_reader(reader);
        let names = Self::columns(battery);
        let header = r
            .headers()
            .map_err(|e| err(TIME_COLUMN, format!("cannot read the header row: {e}")))?
            .clone();
        let mut index = [0usize; 4];
        for (slot, name) in index.iter_mut().zip(&names) {
            *slot = header.iter().position(|h| h == name).ok_or_else(|| {
                let batteries: Vec<&str> = header
                    .iter()
                    .filter(|h| h.starts_with("battery") && h.ends_with("_soc"))
                    .collect();
                let have = if batteries.is_empty() {
                    "no battery columns".to_string()
                } else {
                    format!("battery columns for {}", batteries.join(", "))
                };
                err(name, format!("missing (the log has {have})"))
            })?;
        }
        let mut cols: [Vec<f64>; 4] = Default::default();
        for (k, rec) in r.records().enumerate() {
            let rec = rec.map_err(|e| err(TIME_COLUMN, format!("line {}: {e}", k + 2)))?;
            for c in 0..4 {
                let field = rec.get(index[c]).ok_or_else(|| {
                    err(
                        &names[c],
                        format!(
                            "line {}: no value (the row has {} fields)",
                            k + 2,
                            rec.len()
                        ),
                    )
                })?;
                let v: f64 = field.parse().map_err(|_| {
                    err(
                        &names[c],
                        format!("line {}: `{field}` is not a number", k + 2),
                    )
                })?;
                cols[c].push(v);
            }
        }
        let [t, v, i, s] = cols;
        Self::checked(source_name, battery, t, v, i, s, Rows::CsvLines)
    }

    /// A log from columns already in memory (e.g. arrays from Python);
    /// `source_name` names the data in errors.
    ///
    /// # Errors
    /// Columns of different lengths, or any rule of [`BatteryLog::read_csv`].
    pub fn from_columns(
        source_name: &str,
        battery: usize,
        time_s: Vec<f64>,
        voltage_v: Vec<f64>,
        current_a: Vec<f64>,
        soc: Vec<f64>,
    ) -> Result<BatteryLog, LogError> {
        let names = Self::columns(battery);
        for (c, len) in [voltage_v.len(), current_a.len(), soc.len()]
            .into_iter()
            .enumerate()
        {
            if len != time_s.len() {
                return Err(LogError {
                    source_name: source_name.to_string(),
                    column: names[c + 1].clone(),
                    rule: format!("{len} values but `{TIME_COLUMN}` has {}", time_s.len()),
                });
            }
        }
        Self::checked(
            source_name,
            battery,
            time_s,
            voltage_v,
            current_a,
            soc,
            Rows::Indices,
        )
    }

    fn checked(
        source_name: &str,
        battery: usize,
        time_s: Vec<f64>,
        voltage_v: Vec<f64>,
        current_a: Vec<f64>,
        soc: Vec<f64>,
        rows: Rows,
    ) -> Result<BatteryLog, LogError> {
        let names = Self::columns(battery);
        let err = |c: usize, rule: String| LogError {
            source_name: source_name.to_string(),
            column: names[c].clone(),
            rule,
        };
        if time_s.len() < MIN_ROWS {
            return Err(err(
                0,
                format!(
                    "too short: {} rows, at least {MIN_ROWS} needed",
                    time_s.len()
                ),
            ));
        }
        for (c, col) in [&time_s, &voltage_v, &current_a, &soc].iter().enumerate() {
            if let Some(k) = col.iter().position(|v| !v.is_finite()) {
                return Err(err(
                    c,
                    format!("{}: {} is not a finite number", rows.at(k), col[k]),
                ));
            }
        }
        if let Some(k) = (1..time_s.len()).find(|&k| time_s[k] <= time_s[k - 1]) {
            return Err(err(
                0,
                format!(
                    "{}: time {} s does not increase (previous {} s)",
                    rows.at(k),
                    time_s[k],
                    time_s[k - 1]
                ),
            ));
        }
        if let Some(k) = voltage_v.iter().position(|&v| v <= 0.0) {
            return Err(err(
                1,
                format!("{}: voltage {} V must be > 0", rows.at(k), voltage_v[k]),
            ));
        }
        if let Some(k) = soc.iter().position(|s| !(0.0..=1.0).contains(s)) {
            return Err(err(
                3,
                format!("{}: SOC {} is not a fraction in 0..=1", rows.at(k), soc[k]),
            ));
        }
        Ok(BatteryLog {
            source_name: source_name.to_string(),
            battery,
            time_s,
            voltage_v,
            current_a,
            soc,
        })
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.time_s.len()
    }

    /// Whether the log has no rows (never, once checked).
    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }

    /// Time from the first to the last row, s.
    pub fn duration_s(&self) -> f64 {
        self.time_s.last().copied().unwrap_or(0.0) - self.time_s.first().copied().unwrap_or(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn csv_text(rows: usize, edit: impl Fn(usize, &mut [String; 5])) -> String {
        let mut t =
            String::from("time_s,speed_mps,battery0_voltage_v,battery0_current_a,battery0_soc\n");
        for k in 0..rows {
            let mut f = [
                format!("{}", k as f64 * 0.5),
                "3.0".into(),
                "670.0".into(),
                "100.0".into(),
                "0.55".into(),
            ];
            edit(k, &mut f);
            t.push_str(&f.join(","));
            t.push('\n');
        }
        t
    }

    fn read(text: &str, battery: usize) -> Result<BatteryLog, LogError> {
        BatteryLog::from_reader(text.as_bytes(), "bench.csv", battery)
    }

    /// The error of battery 0's log whose row `row` has `value` in field `field`.
    fn bad_cell(row: usize, field: usize, value: &str) -> LogError {
        read(
            &csv_text(12, |k, f| {
                if k == row {
                    f[field] = value.into();
                }
            }),
            0,
        )
        .unwrap_err()
    }

    #[test]
    fn reads_the_columns_and_ignores_the_others() {
        let log = read(&csv_text(12, |_, _| {}), 0).unwrap();
        assert_eq!(log.len(), 12);
        assert_eq!(log.time_s[3], 1.5);
        assert_eq!(log.voltage_v[0], 670.0);
        assert_eq!(log.current_a[11], 100.0);
        assert_eq!(log.soc[5], 0.55);
        assert_eq!(log.duration_s(), 5.5);
    }

    #[test]
    fn bad_logs_name_the_file_and_the_column() {
        // missing column (battery 1 is not in the log)
        let e = read(&csv_text(12, |_, _| {}), 1).unwrap_err();
        assert_eq!(e.column, "battery1_voltage_v");
        assert!(
            e.to_string()
                .starts_with("bench.csv: column `battery1_voltage_v`: missing"),
            "{e}"
        );
        assert!(e.rule.contains("battery0_soc"), "{e}");
        // non-monotone time
        let e = bad_cell(6, 0, "2.0");
        assert_eq!(e.column, "time_s");
        assert!(e.rule.contains("line 8"), "{e}");
        // NaN
        let e = bad_cell(4, 2, "NaN");
        assert_eq!(e.column, "battery0_voltage_v");
        assert!(e.rule.contains("line 6") && e.rule.contains("NaN"), "{e}");
        // not a number
        let e = bad_cell(2, 3, "12 A");
        assert_eq!(e.column, "battery0_current_a");
        // too short
        let e = read(&csv_text(MIN_ROWS - 1, |_, _| {}), 0).unwrap_err();
        assert_eq!(e.column, "time_s");
        assert!(e.rule.starts_with("too short"), "{e}");
        // SOC in percent
        let e = read(&csv_text(12, |_, f| f[4] = "55.0".into()), 0).unwrap_err();
        assert_eq!(e.column, "battery0_soc");
        // a short row
        let mut text = csv_text(12, |_, _| {});
        text.push_str("6.0,3.0\n");
        let e = read(&text, 0).unwrap_err();
        assert_eq!(e.column, "battery0_voltage_v");
        assert!(e.rule.contains("line 14"), "{e}");
        // every message is one line
        assert!(!e.to_string().contains('\n'));
    }

    #[test]
    fn columns_from_memory_are_checked_alike() {
        let n = 12;
        let t: Vec<f64> = (0..n).map(|k| k as f64).collect();
        let ok = BatteryLog::from_columns(
            "arrays",
            2,
            t.clone(),
            vec![600.0; n],
            vec![0.0; n],
            vec![0.5; n],
        )
        .unwrap();
        assert_eq!(ok.battery, 2);
        let e = BatteryLog::from_columns(
            "arrays",
            2,
            t,
            vec![600.0; n],
            vec![0.0; n - 1],
            vec![0.5; n],
        )
        .unwrap_err();
        assert_eq!(e.column, "battery2_current_a");
        assert_eq!(
            e.to_string(),
            "arrays: column `battery2_current_a`: 11 values but `time_s` has 12"
        );
    }
}

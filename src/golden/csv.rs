//! Reading and writing the golden CSV (spec/golden-format.md).

use super::{valid_status, Trajectory, COLUMNS, CONTRACTION_VALUES, FORMAT_VERSION, NCOL, REQUIRED, STATUSES};
use crate::error::FormatError;

/// Where a column of the file goes.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Slot {
    Numeric(usize),
    Own(usize),
    Status,
    Contraction,
    Ignored,
}

impl Trajectory {
    /// The CSV text: the columns of [`COLUMNS`] the trajectory has, in that order, then those of
    /// a model of one's own, then `status,contraction`.
    pub fn to_csv(&self) -> String {
        let mut s = String::new();
        s.push_str(&format!("# mpcc golden trajectory, format {FORMAT_VERSION}\n"));
        for (k, v) in &self.header {
            s.push_str(&format!("# {k}: {v}\n"));
        }
        let columns: Vec<usize> = (0..NCOL).filter(|&j| self.present[j]).collect();
        let names: Vec<&str> =
            columns.iter().map(|&j| COLUMNS[j]).chain(self.own.iter().map(|(n, _)| n.as_str())).collect();
        s.push_str(&names.join(","));
        s.push_str(",status,contraction\n");
        for (i, row) in self.rows.iter().enumerate() {
            // k is the key: an integer; the rest lossless
            let k = if row[0].fract() == 0.0 && row[0].abs() < 1e15 {
                format!("{}", row[0] as i64)
            } else {
                format!("{:?}", row[0])
            };
            let own = self.own.iter().map(|(_, v)| format!("{:?}", v.get(i).copied().unwrap_or(f64::NAN)));
            let cells: Vec<String> =
                std::iter::once(k).chain(columns[1..].iter().map(|&j| format!("{:?}", row[j]))).chain(own).collect();
            s.push_str(&cells.join(","));
            for text in [&self.status, &self.contraction] {
                s.push(',');
                s.push_str(text.get(i).map_or("", String::as_str));
            }
            s.push('\n');
        }
        s
    }

    /// Parses the CSV text; `file` names the source in errors (with line and column).
    pub fn from_csv(text: &str, file: &str) -> Result<Self, FormatError> {
        let err =
            |line: usize, col: usize, msg: String| FormatError::new(file, format!("line {line}, column {col}: {msg}"));
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let mut t = Trajectory::default();
        let mut slots: Option<Vec<Slot>> = None;
        let mut first_line = true;
        for (i, line) in text.lines().enumerate() {
            let ln = i + 1;
            if first_line {
                let version = line
                    .strip_prefix("# mpcc golden trajectory, format ")
                    .and_then(|v| v.trim().parse::<u32>().ok())
                    .filter(|v| (1..=FORMAT_VERSION).contains(v));
                if version.is_none() {
                    return Err(err(
                        ln,
                        1,
                        format!("first line must be `# mpcc golden trajectory, format N`, N in 1..={FORMAT_VERSION}"),
                    ));
                }
                first_line = false;
                continue;
            }
            if let Some(rest) = line.strip_prefix('#') {
                if let Some((k, v)) = rest.trim().split_once(": ") {
                    t.header.insert(k.trim().to_string(), v.trim().to_string());
                }
                continue;
            }
            if line.trim().is_empty() {
                continue;
            }
            let cells: Vec<&str> = line.split(',').collect();
            let Some(slots) = &slots else {
                slots = Some(column_line(&cells, ln, &err, &mut t)?);
                continue;
            };
            if cells.len() != slots.len() {
                return Err(err(
                    ln,
                    1,
                    format!(
                        "expected {} fields as in the column line, found {} (truncated row?)",
                        slots.len(),
                        cells.len()
                    ),
                ));
            }
            let mut row = [f64::NAN; NCOL];
            let mut col = 1;
            for (c, slot) in cells.iter().zip(slots) {
                let cell = c.trim();
                match *slot {
                    Slot::Numeric(j) if cell.is_empty() && REQUIRED.contains(&COLUMNS[j]) => {
                        return Err(err(ln, col, format!("empty cell in the required column `{}`", COLUMNS[j])));
                    }
                    Slot::Numeric(_) if cell.is_empty() => {} // a missing value of an optional column
                    Slot::Numeric(j) => {
                        row[j] = cell.parse::<f64>().map_err(|_| {
                            err(ln, col, format!("`{cell}` in column `{}` is not a number", COLUMNS[j]))
                        })?;
                    }
                    Slot::Own(j) => {
                        let v = if cell.is_empty() {
                            f64::NAN
                        } else {
                            cell.parse::<f64>().map_err(|_| {
                                err(ln, col, format!("`{cell}` in column `{}` is not a number", t.own[j].0))
                            })?
                        };
                        t.own[j].1.push(v);
                    }
                    Slot::Status if !valid_status(cell) => {
                        return Err(err(
                            ln,
                            col,
                            format!("status `{cell}` is not one of {} (optionally +fallback)", STATUSES.join(", ")),
                        ));
                    }
                    Slot::Status => t.status.push(cell.to_string()),
                    Slot::Contraction if !CONTRACTION_VALUES.contains(&cell) => {
                        return Err(err(
                            ln,
                            col,
                            format!("contraction `{cell}` is not one of {}", CONTRACTION_VALUES.join(", ")),
                        ));
                    }
                    Slot::Contraction => t.contraction.push(cell.to_string()),
                    Slot::Ignored => {}
                }
                col += c.chars().count() + 1;
            }
            // rows are keyed by k: integers, strictly increasing
            let k = row[0];
            if !(k.is_finite() && k >= 0.0 && k.fract() == 0.0 && k <= 1e15) {
                return Err(err(ln, 1, format!("k = {k} is not a non-negative integer")));
            }
            if let Some(prev) = t.rows.last().map(|r| r[0]).filter(|&p| k <= p) {
                return Err(err(ln, 1, format!("k = {k} after k = {prev}: rows must have strictly increasing k")));
            }
            t.rows.push(row);
        }
        if slots.is_none() {
            return Err(FormatError::new(file, "no column line: empty or truncated file"));
        }
        if t.rows.is_empty() {
            return Err(FormatError::new(file, "no data rows: empty or truncated trajectory"));
        }
        Ok(t)
    }
}

/// The slots of a column line: every required column present, none twice.
fn column_line(
    cells: &[&str],
    ln: usize,
    err: &dyn Fn(usize, usize, String) -> FormatError,
    t: &mut Trajectory,
) -> Result<Vec<Slot>, FormatError> {
    let mut slots = Vec::with_capacity(cells.len());
    for (i, c) in cells.iter().enumerate() {
        let name = c.trim();
        if cells[..i].iter().any(|p| p.trim() == name) {
            return Err(err(ln, 1, format!("column `{name}` appears twice in the column line")));
        }
        let slot = match name {
            "status" => Slot::Status,
            "contraction" => Slot::Contraction,
            _ => match COLUMNS.iter().position(|n| *n == name) {
                Some(j) => {
                    t.present[j] = true;
                    Slot::Numeric(j)
                }
                None if super::is_own_column(name) => {
                    t.own.push((name.to_string(), Vec::new()));
                    Slot::Own(t.own.len() - 1)
                }
                None => {
                    t.ignored.push(name.to_string());
                    Slot::Ignored
                }
            },
        };
        slots.push(slot);
    }
    let missing: Vec<&str> = REQUIRED.iter().copied().filter(|r| !cells.iter().any(|c| c.trim() == *r)).collect();
    if !missing.is_empty() {
        return Err(err(
            ln,
            1,
            format!(
                "the column line lacks the required column(s) {} (required: {}; spec/golden-format.md)",
                missing.join(", "),
                REQUIRED.join(",")
            ),
        ));
    }
    Ok(slots)
}

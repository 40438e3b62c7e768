//! Experiment reports: `results.json`, `results.md`, `results.csv` and PNG plots in one folder.
use super::ExperimentError;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A report folder.
#[derive(Debug, Clone)]
pub struct Report {
    dir: PathBuf,
}

/// What to draw: columns of a CSV in the report folder (see `scripts/plot.py`).
#[derive(Debug, Clone)]
pub struct PlotSpec<'a> {
    pub csv: &'a str,
    pub png: &'a str,
    pub x: &'a str,
    pub y: &'a [&'a str],
    pub group: Option<&'a str>,
    pub title: &'a str,
    pub xlabel: &'a str,
    pub ylabel: &'a str,
    /// Equal axis scales (for paths in a plane).
    pub equal: bool,
}

impl Report {
    pub fn create(dir: &Path) -> Result<Report, ExperimentError> {
        std::fs::create_dir_all(dir).map_err(ExperimentError::io(dir))?;
        Ok(Report {
            dir: dir.to_path_buf(),
        })
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    pub fn write(&self, name: &str, text: &str) -> Result<PathBuf, ExperimentError> {
        let p = self.path(name);
        std::fs::write(&p, text).map_err(ExperimentError::io(&p))?;
        Ok(p)
    }

    pub fn write_json(
        &self,
        name: &str,
        value: &impl Serialize,
    ) -> Result<PathBuf, ExperimentError> {
        let text = serde_json::to_string_pretty(value).map_err(|source| ExperimentError::Json {
            what: name.into(),
            source,
        })?;
        self.write(name, &(text + "\n"))
    }

    /// Writes a CSV with a header row; every row must have the header's length.
    pub fn write_csv(
        &self,
        name: &str,
        header: &[&str],
        rows: &[Vec<String>],
    ) -> Result<PathBuf, ExperimentError> {
        let mut out = header.join(",");
        out.push('\n');
        for r in rows {
            debug_assert_eq!(r.len(), header.len());
            out.push_str(&r.join(","));
            out.push('\n');
        }
        self.write(name, &out)
    }

    /// Renders a PNG with the project venv's matplotlib (`scripts/plot.py`).
    pub fn plot(&self, spec: &PlotSpec<'_>) -> Result<PathBuf, ExperimentError> {
        let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
        let python = repo.join(".deps/venv/bin/python");
        if !python.exists() {
            return Err(ExperimentError::Plot(format!(
                "{} is missing, so {} cannot be drawn: run `python3 scripts/setup.py`",
                python.display(),
                spec.png
            )));
        }
        let out = self.path(spec.png);
        let mut cmd = Command::new(&python);
        cmd.arg(repo.join("scripts/plot.py"))
            .arg("--csv")
            .arg(self.path(spec.csv))
            .arg("--out")
            .arg(&out)
            .args([
                "--x",
                spec.x,
                "--title",
                spec.title,
                "--xlabel",
                spec.xlabel,
                "--ylabel",
                spec.ylabel,
            ]);
        for y in spec.y {
            cmd.args(["--y", y]);
        }
        if let Some(g) = spec.group {
            cmd.args(["--group", g]);
        }
        if spec.equal {
            cmd.arg("--equal");
        }
        let res = cmd.output().map_err(ExperimentError::io(&python))?;
        if !res.status.success() {
            return Err(ExperimentError::Plot(format!(
                "plotting {} failed: {}",
                spec.png,
                String::from_utf8_lossy(&res.stderr).trim()
            )));
        }
        Ok(out)
    }
}

/// A Markdown table.
pub fn md_table(header: &[&str], rows: &[Vec<String>]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "| {} |", header.join(" | "));
    let _ = writeln!(
        s,
        "|{}|",
        header.iter().map(|_| "---").collect::<Vec<_>>().join("|")
    );
    for r in rows {
        let _ = writeln!(s, "| {} |", r.join(" | "));
    }
    s
}

/// Mean and (population) standard deviation.
pub fn mean_std(xs: &[f64]) -> (f64, f64) {
    if xs.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let n = xs.len() as f64;
    let m = xs.iter().sum::<f64>() / n;
    let v = xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n;
    (m, v.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_std_and_table() {
        let (m, s) = mean_std(&[1.0, 3.0]);
        assert_eq!((m, s), (2.0, 1.0));
        let t = md_table(&["a", "b"], &[vec!["1".into(), "2".into()]]);
        assert_eq!(t, "| a | b |\n|---|---|\n| 1 | 2 |\n");
    }
}

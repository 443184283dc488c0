//! `granite sweep`: one scenario run once per value of one dotted key (`--vary joints.0.lambda_u=1,3,10`),
//! each into its own directory, and `DIR/sweep.csv` summarising every run's stress–strain curve:
//!
//! `value,peak_stress,strain_at_peak,post_peak_slope,post_peak_to,now_<flag>…,ever_<flag>…,stopped_at,dir`
//!
//! - the peak is the row of the largest |stress| (its sign kept: compression peaks are negative);
//! - the post-peak slope is the secant from the peak to the first later row whose |stress| has fallen
//!   to half the peak's, `(σ − σ_p)/(ε − ε_p)` in stress units per unit strain (`post_peak_to = half`);
//!   when the stress never falls that far, the secant to the last row (`end`); none when the peak is
//!   the last row (`none`, NaN). A steep softening gives a large |slope|, a gradual one a small |slope|;
//! - the failure counts are `summary.json` `failure_now` / `failure_past` at the end of the run.
//!
//! Stress and strain are history columns (default `stress`, `strain`; `[[history]] scale` turns a
//! reaction into a stress and a displacement into a strain). Runs go one after another, each on
//! `threads` subdomains.

use crate::error::{Error, Result};
use crate::laws::joint::flags::NAMES;
use std::path::{Path, PathBuf};

/// What to sweep.
#[derive(Clone, Debug)]
pub struct SweepOptions {
    /// Scenario file.
    pub scenario: PathBuf,
    /// Directory of the runs and `sweep.csv`.
    pub out: PathBuf,
    /// The dotted key varied.
    pub key: String,
    /// Its values, as `--set` takes them.
    pub values: Vec<String>,
    /// `--set` overrides applied to every run.
    pub sets: Vec<String>,
    /// Subdomains per run.
    pub threads: usize,
    /// History column of the stress.
    pub stress: String,
    /// History column of the strain.
    pub strain: String,
    /// A line on stderr per run.
    pub progress: bool,
}

/// One row of `sweep.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepRow {
    /// The value, as given.
    pub value: String,
    /// Stress at the peak.
    pub peak_stress: f64,
    /// Strain at the peak.
    pub strain_at_peak: f64,
    /// Post-peak secant slope (see the module doc).
    pub post_peak_slope: f64,
    /// `half`, `end` or `none`.
    pub post_peak_to: &'static str,
    /// Sub-contacts per failure flag at the end, now and ever.
    pub now: Vec<u64>,
    /// See `now`.
    pub ever: Vec<u64>,
    /// The stage that ended the run at its step limit (`summary.json` `stopped_at`), empty when the
    /// run's schedule ran to its end.
    pub stopped_at: String,
    /// The run's directory.
    pub dir: PathBuf,
}

/// Parses `--vary KEY=v1,v2,...`.
pub fn parse_vary(v: &str) -> std::result::Result<(String, Vec<String>), String> {
    let (key, values) = v.split_once('=').ok_or_else(|| format!("'{v}': expected KEY=v1,v2,..."))?;
    let values: Vec<String> = values.split(',').map(|s| s.trim().to_string()).collect();
    if key.trim().is_empty() || values.iter().any(|s| s.is_empty()) {
        return Err(format!("'{v}': expected KEY=v1,v2,... with no empty value"));
    }
    Ok((key.trim().to_string(), values))
}

/// The curve's peak and post-peak secant: `(peak, strain at peak, slope, to)`.
pub fn curve_metrics(strain: &[f64], stress: &[f64]) -> (f64, f64, f64, &'static str) {
    let Some(k) = (0..stress.len()).max_by(|&a, &b| stress[a].abs().total_cmp(&stress[b].abs())) else {
        return (f64::NAN, f64::NAN, f64::NAN, "none");
    };
    let (sp, ep) = (stress[k], strain[k]);
    if k + 1 == stress.len() {
        return (sp, ep, f64::NAN, "none");
    }
    let half = (k + 1..stress.len()).find(|&j| stress[j].abs() <= 0.5 * sp.abs());
    let (j, to) = match half {
        Some(j) => (j, "half"),
        None => (stress.len() - 1, "end"),
    };
    (sp, ep, (stress[j] - sp) / (strain[j] - ep), to)
}

/// The directory name of one value: the key's last part and the value, other characters as `_`.
fn dir_name(key: &str, value: &str) -> String {
    let last = key.rsplit('.').next().unwrap_or(key);
    format!("{last}={value}")
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() || "=-_.+".contains(c) { c } else { '_' })
        .collect()
}

/// Runs the sweep and writes `sweep.csv`; returns its rows.
pub fn sweep(opts: &SweepOptions) -> Result<Vec<SweepRow>> {
    use super::{CheckpointPolicy, Progress, RunOptions, Simulation};
    // Every value is loaded and checked, and every directory name told apart, before the first run.
    let mut loaded = Vec::with_capacity(opts.values.len());
    let mut names: std::collections::BTreeMap<String, &str> = Default::default();
    for value in &opts.values {
        let mut sets = opts.sets.clone();
        sets.push(format!("{}={value}", opts.key));
        let (scenario, src) = crate::scenario::load(&opts.scenario, &sets)?;
        let name = dir_name(&opts.key, value);
        if let Some(other) = names.insert(name.clone(), value) {
            return Err(Error::Input {
                location: format!("--vary {}", opts.key),
                message: format!(
                    "the values '{other}' and '{value}' would both run in {}: give values that differ in letters, \
                     digits or '=-_.+'",
                    opts.out.join(&name).display()
                ),
            });
        }
        loaded.push((scenario, src, opts.out.join(name)));
    }
    std::fs::create_dir_all(&opts.out).map_err(|e| Error::io(&opts.out, e))?;
    let mut rows = Vec::new();
    for (i, (value, (scenario, src, dir))) in opts.values.iter().zip(loaded).enumerate() {
        let t0 = std::time::Instant::now();
        let mut sim = Simulation::new(scenario, &src)?;
        let ro = RunOptions {
            progress: Progress::Off,
            checkpoints: CheckpointPolicy::none(),
            release_zones: true,
            ..RunOptions::threads(opts.threads)
        };
        let summary = sim.run_with(&dir, &ro)?;
        let row = measure(&dir, value, &opts.stress, &opts.strain, &summary)?;
        if opts.progress {
            eprintln!(
                "sweep [{}/{}] {}={value}: peak {:.4e} at strain {:.4e}, post-peak slope {:.4e} ({}), {:.1} s",
                i + 1,
                opts.values.len(),
                opts.key,
                row.peak_stress,
                row.strain_at_peak,
                row.post_peak_slope,
                row.post_peak_to,
                t0.elapsed().as_secs_f64()
            );
            if !row.stopped_at.is_empty() {
                eprintln!(
                    "sweep [{}/{}]: stopped after stage '{}' at its step limit",
                    i + 1,
                    opts.values.len(),
                    row.stopped_at
                );
            }
        }
        rows.push(row);
        // Rewritten after every run, so a sweep stopped part-way keeps the rows it finished.
        write_csv(&opts.out.join("sweep.csv"), &rows)?;
    }
    Ok(rows)
}

fn measure(dir: &Path, value: &str, stress: &str, strain: &str, s: &crate::io::summary::Summary) -> Result<SweepRow> {
    let (head, rows) = crate::io::history::read(&dir.join("history.csv"))?;
    let col = |n: &str| {
        head.iter().position(|h| h == n).ok_or_else(|| Error::Input {
            location: format!("--{}", if n == stress { "stress" } else { "strain" }),
            message: format!("history.csv has no column '{n}' (its columns: {})", head[3..].join(", ")),
        })
    };
    let (is, ie) = (col(stress)?, col(strain)?);
    let sig: Vec<f64> = rows.iter().map(|r| r.0[is]).collect();
    let eps: Vec<f64> = rows.iter().map(|r| r.0[ie]).collect();
    let (peak_stress, strain_at_peak, post_peak_slope, post_peak_to) = curve_metrics(&eps, &sig);
    let count = |m: &std::collections::BTreeMap<String, usize>| {
        NAMES.iter().map(|n| m.get(*n).copied().unwrap_or(0) as u64).collect()
    };
    Ok(SweepRow {
        value: value.to_string(),
        peak_stress,
        strain_at_peak,
        post_peak_slope,
        post_peak_to,
        now: count(&s.failure_now),
        ever: count(&s.failure_past),
        stopped_at: s.stopped_at.clone().unwrap_or_default(),
        dir: dir.to_path_buf(),
    })
}

fn write_csv(path: &Path, rows: &[SweepRow]) -> Result<()> {
    let mut text = String::from("value,peak_stress,strain_at_peak,post_peak_slope,post_peak_to");
    for prefix in ["now", "ever"] {
        for n in NAMES {
            text.push_str(&format!(",{prefix}_{n}"));
        }
    }
    text.push_str(",stopped_at,dir\n");
    for r in rows {
        text.push_str(&format!(
            "{},{},{},{},{}",
            r.value, r.peak_stress, r.strain_at_peak, r.post_peak_slope, r.post_peak_to
        ));
        for c in r.now.iter().chain(&r.ever) {
            text.push_str(&format!(",{c}"));
        }
        // Stage names hold no comma or quote (the scenario's checks refuse them).
        text.push_str(&format!(",{},{}\n", r.stopped_at, r.dir.display()));
    }
    // Written beside and renamed over: it is rewritten after every run, and a sweep killed while writing
    // must keep the rows of the last complete write.
    let tmp = path.with_extension("csv.tmp");
    std::fs::write(&tmp, text).map_err(|e| Error::io(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn peak_and_post_peak_secant() {
        let eps = [0.0, 1.0, 2.0, 3.0, 4.0];
        let (p, e, s, to) = curve_metrics(&eps, &[0.0, 5.0, 10.0, 6.0, 4.0]);
        assert_eq!((p, e, to), (10.0, 2.0, "half"));
        assert_eq!(s, (4.0 - 10.0) / 2.0);
        let (_, _, s, to) = curve_metrics(&eps, &[0.0, 5.0, 10.0, 9.0, 8.0]);
        assert_eq!((s, to), (-1.0, "end"));
        let (p, _, s, to) = curve_metrics(&eps, &[0.0, -5.0, -10.0, -4.0, 0.0]);
        assert_eq!((p, to), (-10.0, "half"));
        assert_eq!(s, 6.0);
        assert_eq!(curve_metrics(&eps[..2], &[0.0, 1.0]).3, "none");
        assert_eq!(
            parse_vary("joints.0.lambda_u=1, 3,10"),
            Ok(("joints.0.lambda_u".into(), vec!["1".into(), "3".into(), "10".into()]))
        );
        assert!(parse_vary("joints.0.lambda_u").is_err() && parse_vary("k=1,,2").is_err());
        assert_eq!(dir_name("joints.0.lambda_u", "3"), "lambda_u=3");
    }
}

//! The settings of a sampled row: `[sampling]` and the row's own keys, `--quick` over both.

use super::load::Experiment;
use super::schema::{ConfigError, PolicyConfig};
use crate::abstraction::{OutOfDomain, Sampled};
use crate::audit::ValidationOptions;

/// The sampled builder and validation of row `i`: row keys override `[sampling]`.
pub(super) fn sampled_method(
    exp: &Experiment,
    i: usize,
    max_substep: f64,
    quick: bool,
) -> Result<(Sampled, ValidationOptions), ConfigError> {
    let c = &exp.config;
    let row = &c.rows[i];
    let Some(s) = &c.sampling else {
        return Err(exp.invalid(
            "sampling",
            format!("row {i} is sampled, so the experiment needs a [sampling] section"),
        ));
    };
    let mut samples = row.samples.or(s.samples).ok_or_else(|| {
        exp.invalid(
            exp.row_key(i, "samples"),
            "a sampled row needs `samples` (in the row or in [sampling])",
        )
    })?;
    let seed = row.seed.or(s.seed).ok_or_else(|| {
        exp.invalid(
            exp.row_key(i, "seed"),
            "a sampled row needs `seed` (in the row or in [sampling])",
        )
    })?;
    if samples == 0 && !s.corners {
        return Err(exp.invalid(
            exp.row_key(i, "samples"),
            "must be at least 1 (or set `corners = true`)",
        ));
    }
    let mut validation = ValidationOptions {
        samples: s.validation_samples,
        random_pairs: s.validation_pairs,
        // Independent of the build streams: a different seed through the same mixer.
        seed: s.validation_seed.unwrap_or(seed ^ 0x9e37_79b9_7f4a_7c15),
        max_witnesses: s.max_witnesses,
        pac_confidence: s.pac_confidence,
        pac_samples: s.pac_samples,
        pac_target: s.pac_target,
        certify: c.spec.kind.certifiable(),
    };
    if !(s.pac_confidence > 0.0 && s.pac_confidence < 1.0) {
        return Err(exp.invalid("sampling.pac_confidence", "must be in (0, 1)"));
    }
    if !(s.pac_target > 0.0 && s.pac_target < 1.0) {
        return Err(exp.invalid("sampling.pac_target", "must be in (0, 1)"));
    }
    if quick {
        if let Some(cap) = c.quick.max_samples {
            samples = samples.min(cap.max(1));
        }
        if let Some(m) = c.quick.validation_samples {
            validation.samples = m;
        }
        if let Some(p) = c.quick.validation_pairs {
            validation.random_pairs = p;
        }
        if let Some(m) = c.quick.pac_samples {
            validation.pac_samples = validation.pac_samples.min(m);
        }
    }
    if validation.samples == 0 {
        return Err(exp.invalid("sampling.validation_samples", "must be at least 1"));
    }
    let policy = match row.policy.unwrap_or(s.policy) {
        PolicyConfig::Conservative => OutOfDomain::Conservative,
        PolicyConfig::Ignore => OutOfDomain::Ignore,
    };
    Ok((
        Sampled {
            samples,
            seed,
            corners: s.corners,
            policy,
            max_substep,
        },
        validation,
    ))
}

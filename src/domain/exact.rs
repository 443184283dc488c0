//! Exact, order-independent summation of f64 values (a fixed-point "long accumulator").
//!
//! Sums that cross subdomains (the unbalanced-force scale, history means) must not depend on how the
//! model is split, or the same scenario would give different bits on different thread counts. Floating
//! addition is not associative, so each value is added exactly into a two's-complement integer of 2240
//! bits spanning every f64 exponent; integer addition is associative, so any split and any order give the
//! same accumulator, and [`ExactSum::value`] rounds it the same way every time. Written here because no
//! well-kept crate offers a mergeable exact accumulator for f64 (`accurate`/`xsum` ports round per merge).

const LIMBS: usize = 35;
/// Bit position of 2^0: the smallest subnormal 2^-1074 sits at bit 0.
const OFFSET: i32 = 1074;

/// An exact sum of f64 values. `Copy`, fixed size, no allocation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ExactSum {
    limbs: [u64; LIMBS],
    /// Non-finite values seen (then `value` is NaN).
    bad: bool,
}

impl Default for ExactSum {
    fn default() -> Self {
        Self { limbs: [0; LIMBS], bad: false }
    }
}

impl ExactSum {
    /// Adds `x` exactly.
    pub fn add(&mut self, x: f64) {
        if x == 0.0 {
            return;
        }
        if !x.is_finite() {
            self.bad = true;
            return;
        }
        let bits = x.to_bits();
        let exp = ((bits >> 52) & 0x7ff) as i32;
        let frac = bits & ((1u64 << 52) - 1);
        let (mant, e) = if exp == 0 { (frac, -1074) } else { (frac | (1u64 << 52), exp - 1075) };
        let pos = (e + OFFSET) as usize;
        let (limb, shift) = (pos / 64, pos % 64);
        let wide = (mant as u128) << shift;
        let parts = [wide as u64, (wide >> 64) as u64];
        if x > 0.0 {
            let mut carry = 0u64;
            for (k, p) in parts.iter().enumerate() {
                let (s1, c1) = self.limbs[limb + k].overflowing_add(*p);
                let (s2, c2) = s1.overflowing_add(carry);
                self.limbs[limb + k] = s2;
                carry = (c1 as u64) + (c2 as u64);
            }
            let mut k = limb + 2;
            while carry != 0 && k < LIMBS {
                let (s, c) = self.limbs[k].overflowing_add(carry);
                self.limbs[k] = s;
                carry = c as u64;
                k += 1;
            }
        } else {
            let mut borrow = 0u64;
            for (k, p) in parts.iter().enumerate() {
                let (s1, b1) = self.limbs[limb + k].overflowing_sub(*p);
                let (s2, b2) = s1.overflowing_sub(borrow);
                self.limbs[limb + k] = s2;
                borrow = (b1 as u64) + (b2 as u64);
            }
            let mut k = limb + 2;
            while borrow != 0 && k < LIMBS {
                let (s, b) = self.limbs[k].overflowing_sub(borrow);
                self.limbs[k] = s;
                borrow = b as u64;
                k += 1;
            }
        }
    }

    /// Adds another accumulator (exactly).
    pub fn merge(&mut self, o: &ExactSum) {
        let mut carry = 0u64;
        for k in 0..LIMBS {
            let (s1, c1) = self.limbs[k].overflowing_add(o.limbs[k]);
            let (s2, c2) = s1.overflowing_add(carry);
            self.limbs[k] = s2;
            carry = (c1 as u64) + (c2 as u64);
        }
        self.bad |= o.bad;
    }

    /// Words of [`ExactSum::to_words`].
    pub const WORDS: usize = LIMBS + 1;

    /// The accumulator as plain words (limbs, then the non-finite flag): what crosses between
    /// processes.
    pub fn to_words(&self, out: &mut [u64]) {
        out[..LIMBS].copy_from_slice(&self.limbs);
        out[LIMBS] = u64::from(self.bad);
    }

    /// The accumulator of [`ExactSum::to_words`].
    pub fn from_words(w: &[u64]) -> Self {
        let mut limbs = [0u64; LIMBS];
        limbs.copy_from_slice(&w[..LIMBS]);
        Self { limbs, bad: w[LIMBS] != 0 }
    }

    /// The sum, rounded from its top 128 significant bits (deterministic; within an ulp of exact).
    pub fn value(&self) -> f64 {
        if self.bad {
            return f64::NAN;
        }
        let negative = self.limbs[LIMBS - 1] >> 63 == 1;
        let mut l = self.limbs;
        if negative {
            // Two's-complement negation.
            let mut carry = 1u64;
            for x in l.iter_mut() {
                let (s, c) = (!*x).overflowing_add(carry);
                *x = s;
                carry = c as u64;
            }
        }
        let Some(top) = (0..LIMBS).rev().find(|&k| l[k] != 0) else {
            return 0.0;
        };
        let (hi, lo_limb) =
            if top == 0 { (l[0] as u128, 0usize) } else { (((l[top] as u128) << 64) | l[top - 1] as u128, top - 1) };
        // hi · 2^(64·lo_limb − OFFSET); the power of two is applied in two exact steps.
        let scale = 64 * lo_limb as i32 - OFFSET;
        let v = hi as f64 * 2f64.powi(scale / 2) * 2f64.powi(scale - scale / 2);
        if negative {
            -v
        } else {
            v
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn order_and_split_do_not_matter() {
        let xs: Vec<f64> = (0..1000).map(|i| ((i * 7919 % 1013) as f64 - 500.0) * 10f64.powi((i % 17) - 8)).collect();
        let mut a = ExactSum::default();
        for x in &xs {
            a.add(*x);
        }
        let mut b1 = ExactSum::default();
        let mut b2 = ExactSum::default();
        for (i, x) in xs.iter().rev().enumerate() {
            if i % 3 == 0 {
                b1.add(*x)
            } else {
                b2.add(*x)
            }
        }
        b1.merge(&b2);
        assert_eq!(a, b1);
        assert_eq!(a.value().to_bits(), b1.value().to_bits());
        let naive: f64 = xs.iter().sum();
        assert!((a.value() - naive).abs() <= 1e-9 * naive.abs().max(1.0));
    }

    #[test]
    fn exact_cases() {
        let mut s = ExactSum::default();
        s.add(1e300);
        s.add(1.0);
        s.add(-1e300);
        assert_eq!(s.value(), 1.0);
        let mut t = ExactSum::default();
        t.add(-2.5);
        t.add(0.25);
        assert_eq!(t.value(), -2.25);
        t.add(5e-324);
        t.add(-5e-324);
        assert_eq!(t.value(), -2.25);
        let mut u = ExactSum::default();
        u.add(0.1);
        u.add(0.2);
        assert_eq!(u.value(), 0.30000000000000004);
        assert_eq!(ExactSum::default().value(), 0.0);
    }
}

//! sin and cos together, for joint angles: the forward kinematics of an arm needs one pair per
//! joint, and libm's `sincos` is a fifth of a sphere-model check. Cody-Waite reduction by pi/2
//! and Cephes' minimax polynomials on [-pi/4, pi/4]: within 2 ulp of libm for |x| < 2^20,
//! libm beyond.

// The constants are the published ones, digit for digit (fdlibm, Cephes).
#![allow(clippy::excessive_precision)]

const FRAC_2_PI: f64 = std::f64::consts::FRAC_2_PI;
// pi/2 = PIO2_HI + PIO2_LO exactly enough for k < 2^20 (fdlibm's split).
const PIO2_HI: f64 = 1.570_796_326_734_125_614_17;
const PIO2_LO: f64 = 6.077_100_506_506_192_249_32e-11;

const SIN: [f64; 6] = [
    1.589_623_015_765_465_680_60e-10,
    -2.505_074_776_285_780_728_66e-8,
    2.755_731_362_138_572_452_13e-6,
    -1.984_126_982_958_953_859_96e-4,
    8.333_333_333_322_118_588_78e-3,
    -1.666_666_666_666_663_072_95e-1,
];
const COS: [f64; 6] = [
    -1.135_853_652_138_768_173_00e-11,
    2.087_570_084_197_473_167_78e-9,
    -2.755_731_417_929_673_881_12e-7,
    2.480_158_728_885_170_453_48e-5,
    -1.388_888_888_887_305_641_16e-3,
    4.166_666_666_666_659_292_18e-2,
];

#[inline]
fn poly(c: &[f64; 6], z: f64) -> f64 {
    ((((c[0] * z + c[1]) * z + c[2]) * z + c[3]) * z + c[4]) * z + c[5]
}

/// (sin x, cos x).
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if x.is_nan() || x.abs() >= 1_048_576.0 {
        return x.sin_cos(); // large or non-finite: libm's careful reduction
    }
    let k = (x * FRAC_2_PI).round();
    let r = (x - k * PIO2_HI) - k * PIO2_LO;
    let z = r * r;
    let s = r + r * z * poly(&SIN, z);
    let c = 1.0 - 0.5 * z + z * z * poly(&COS, z);
    match (k as i64) & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn agrees_with_libm() {
        let mut rng = Rng::new(77, 0);
        let mut worst = 0.0f64;
        for i in 0..200_000 {
            let x = if i % 2 == 0 { rng.range(-7.0, 7.0) } else { rng.range(-1e5, 1e5) };
            let (s, c) = sin_cos(x);
            let (es, ec) = x.sin_cos();
            worst = worst.max((s - es).abs()).max((c - ec).abs());
        }
        assert!(worst < 4e-15, "worst {worst:e}");
        for x in [0.0, -0.0, std::f64::consts::FRAC_PI_4, std::f64::consts::PI, -std::f64::consts::FRAC_PI_2, 2e6, f64::NAN] {
            let (s, c) = sin_cos(x);
            let (es, ec) = x.sin_cos();
            assert!((s - es).abs() < 1e-15 || (s.is_nan() && es.is_nan()), "{x}");
            assert!((c - ec).abs() < 1e-15 || (c.is_nan() && ec.is_nan()), "{x}");
        }
    }
}

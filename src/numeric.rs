//! Small numerical routines shared by modules that must not depend on each other (optics, light field).

/// Golden-section search for the maximum of a unimodal `f` on [a, b]. Stops when the bracket is no
/// wider than `tolerance` or after `max_iterations` shrinks (each costs one evaluation), and returns
/// the better of the two interior points with its value. Errors from `f` end the search.
pub fn golden_section_max<E>(
    mut f: impl FnMut(f64) -> Result<f64, E>,
    mut a: f64,
    mut b: f64,
    tolerance: f64,
    max_iterations: usize,
) -> Result<(f64, f64), E> {
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let mut x1 = b - g * (b - a);
    let mut x2 = a + g * (b - a);
    let mut f1 = f(x1)?;
    let mut f2 = f(x2)?;
    let mut k = 0;
    while b - a > tolerance && k < max_iterations {
        if f1 >= f2 {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - g * (b - a);
            f1 = f(x1)?;
        } else {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + g * (b - a);
            f2 = f(x2)?;
        }
        k += 1;
    }
    Ok(if f1 >= f2 { (x1, f1) } else { (x2, f2) })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_vertex_of_a_parabola() {
        let (x, fx) = golden_section_max(
            |x| Ok::<_, ()>(-(x - 0.3).powi(2) + 2.0),
            -1.0,
            1.0,
            1e-9,
            usize::MAX,
        )
        .unwrap();
        // Near the vertex f is flat to within rounding: x is resolved to ~√ε, not to the tolerance.
        assert!(
            (x - 0.3).abs() < 1e-7 && (fx - 2.0).abs() < 1e-14,
            "{x} {fx}"
        );
        // The iteration cap stops it early: after 10 shrinks the bracket is 2 · 0.618¹⁰ ≈ 0.016 wide.
        let mut calls = 0;
        let (x, _) = golden_section_max(
            |x| {
                calls += 1;
                Ok::<_, ()>(-(x - 0.3f64).powi(2))
            },
            -1.0,
            1.0,
            0.0,
            10,
        )
        .unwrap();
        assert_eq!(calls, 12);
        assert!((x - 0.3).abs() < 0.02);
    }
}

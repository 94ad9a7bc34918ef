//! LAPACK drivers against independent references (naive products, cyclic Jacobi
//! eigenvalues, one-sided Jacobi singular values, known constructed spectra), on both
//! backends (see `common`), including degenerate inputs: repeated eigenvalues,
//! rank-deficient and zero matrices, n = 0 and 1, tall and wide SVDs, leading dimensions
//! larger than the row count, workspace queries, minimum workspaces and INFO codes.
#![allow(
    clippy::byte_char_slices,
    clippy::type_complexity,
    clippy::needless_range_loop,
    clippy::too_many_arguments
)]

mod common;
use common::*;

// ------------------------------------------------------------------------------------
// POTRF / POTRS
// ------------------------------------------------------------------------------------

#[test]
fn potrf_reconstructs_and_leaves_other_triangle() {
    let mut rng = Rng::new(10);
    for be in backends() {
        for &n in &[0usize, 1, 2, 3, 5, 17, 63, 64, 65, 130, 200] {
            for &uplo in &[b'U', b'L', b'l'] {
                let lower = uplo != b'U';
                let a0 = Mat::random_spd(&mut rng, n, 3);
                let mut a = a0.clone();
                a.fill_strict(lower, f64::NAN); // must be neither read nor written
                let before = a.clone();
                let info = be.dpotrf(uplo, &mut a);
                assert_eq!(info, 0, "{} potrf n={n}", be.name);
                assert!(a.padding_intact());
                for j in 0..n {
                    for i in 0..n {
                        if (lower && i < j) || (!lower && i > j) {
                            assert_eq!(
                                a.get(i, j).to_bits(),
                                before.get(i, j).to_bits(),
                                "{} potrf n={n} wrote the other triangle",
                                be.name
                            );
                        }
                    }
                }
                // L L^T or U^T U
                let f = Mat::from_fn(n, n, 0, |i, j| {
                    if (lower && i >= j) || (!lower && i <= j) {
                        a.get(i, j)
                    } else {
                        0.0
                    }
                });
                let rec = if lower { f.mul(&f.t()) } else { f.t().mul(&f) };
                let a0s = Mat::from_fn(n, n, 0, |i, j| a0.get(i, j));
                assert!(
                    rec.max_diff(&a0s) <= 1e-12 * a0s.max_abs().max(1.0),
                    "{} potrf n={n} {}",
                    be.name,
                    uplo as char
                );
                for i in 0..n {
                    assert!(a.get(i, i) > 0.0);
                }

                // POTRS with several right-hand sides and a padded B
                for &nrhs in &[0usize, 1, 4] {
                    let x = Mat::random(&mut rng, n, nrhs, 0);
                    let bb = a0s.mul(&x);
                    let mut b = Mat::from_fn(n, nrhs, 2, |i, j| bb.get(i, j));
                    let info = be.dpotrs(uplo, &a, &mut b);
                    assert_eq!(info, 0);
                    assert!(b.padding_intact());
                    let got = Mat::from_fn(n, nrhs, 0, |i, j| b.get(i, j));
                    assert!(
                        got.max_diff(&x) < 1e-9,
                        "{} potrs n={n} nrhs={nrhs}: {}",
                        be.name,
                        got.max_diff(&x)
                    );
                }
            }
        }
    }
}

#[test]
fn potrf_reports_the_failing_minor() {
    for be in backends() {
        // diag(1, 2, -1, 3): third leading minor not positive
        let mut a = Mat::from_fn(4, 4, 1, |i, j| if i == j { [1.0, 2.0, -1.0, 3.0][i] } else { 0.0 });
        assert_eq!(be.dpotrf(b'L', &mut a), 3, "{}", be.name);
        // PSD, rank deficient: [[1,1,0],[1,1,0],[0,0,1]] fails exactly at 2
        for uplo in [b'U', b'L'] {
            let mut a = Mat::from_fn(3, 3, 0, |i, j| {
                [[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 1.0]][i][j]
            });
            assert_eq!(be.dpotrf(uplo, &mut a), 2, "{}", be.name);
        }
        // zero matrix, NaN on the diagonal
        let mut a = Mat::zeros(5, 5);
        assert_eq!(be.dpotrf(b'U', &mut a), 1);
        let mut a = Mat::from_fn(3, 3, 0, |i, j| {
            if i == j {
                if i == 1 {
                    f64::NAN
                } else {
                    4.0
                }
            } else {
                0.0
            }
        });
        // (reference LAPACK tests DISNAN(AJJ); OpenBLAS 0.3.21's own POTRF does not and
        // returns INFO = 0 with NaN in the factor)
        if !be.openblas {
            assert_eq!(be.dpotrf(b'U', &mut a), 2, "{}", be.name);
        }
        // large matrix failing late (blocked path)
        let mut rng = Rng::new(11);
        let mut a = Mat::random_spd(&mut rng, 150, 0);
        for j in 0..150 {
            a.set(140, j, 0.0);
            a.set(j, 140, 0.0);
        }
        assert_eq!(be.dpotrf(b'L', &mut a), 141, "{}", be.name);
    }
}

#[test]
fn potrf_potrs_illegal_arguments() {
    for be in backends() {
        let mut a = Mat::eye(3);
        let call = |uplo: u8, n: I, lda: I, a: &mut Mat| {
            let mut info = 0;
            faer_lapack::take_last_error();
            unsafe { (be.potrf)(&ch(uplo), &n, a.mptr(), &lda, &mut info) };
            info
        };
        assert_eq!(call(b'X', 3, 3, &mut a), -1);
        assert_eq!(call(b'U', -1, 3, &mut a), -2);
        assert_eq!(call(b'U', 3, 2, &mut a), -4);
        assert_eq!(call(b'U', 0, 0, &mut a), -4);
        if be.observable_xerbla {
            assert_eq!(faer_lapack::take_last_error(), Some(("DPOTRF", 4)));
        }
        assert!(a.same_bits(&Mat::eye(3)));
        let mut b = Mat::zeros(3, 2);
        let pcall = |uplo: u8, n: I, nrhs: I, lda: I, ldb: I, b: &mut Mat| {
            let mut info = 0;
            unsafe { (be.potrs)(&ch(uplo), &n, &nrhs, a.ptr(), &lda, b.mptr(), &ldb, &mut info) };
            info
        };
        assert_eq!(pcall(b'X', 3, 2, 3, 3, &mut b), -1);
        assert_eq!(pcall(b'L', -1, 2, 3, 3, &mut b), -2);
        assert_eq!(pcall(b'L', 3, -1, 3, 3, &mut b), -3);
        assert_eq!(pcall(b'L', 3, 2, 2, 3, &mut b), -5);
        assert_eq!(pcall(b'L', 3, 2, 3, 2, &mut b), -7);
    }
}

// ------------------------------------------------------------------------------------
// GESV
// ------------------------------------------------------------------------------------

/// Applies LAPACK row interchanges `ipiv` to a copy of `a`.
fn apply_ipiv(a: &Mat, ipiv: &[I]) -> Mat {
    let mut p = Mat::from_fn(a.m, a.n, 0, |i, j| a.get(i, j));
    for (i, &ip) in ipiv.iter().enumerate() {
        let r = ip as usize - 1;
        assert!(r >= i && r < a.m, "ipiv[{i}] = {ip} out of range");
        for j in 0..a.n {
            let t = p.get(i, j);
            p.set(i, j, p.get(r, j));
            p.set(r, j, t);
        }
    }
    p
}

fn lu_product(f: &Mat) -> Mat {
    let n = f.n;
    let l = Mat::from_fn(n, n, 0, |i, j| {
        if i == j {
            1.0
        } else if i > j {
            f.get(i, j)
        } else {
            0.0
        }
    });
    let u = Mat::from_fn(n, n, 0, |i, j| if i <= j { f.get(i, j) } else { 0.0 });
    l.mul(&u)
}

#[test]
fn gesv_factors_and_solves() {
    with_big_stack(gesv_factors_and_solves_body);
}

fn gesv_factors_and_solves_body() {
    let mut rng = Rng::new(20);
    for be in backends() {
        for &n in &[0usize, 1, 2, 5, 16, 17, 40, 100, 150] {
            for &nrhs in &[0usize, 1, 3] {
                if nrhs == 0 && be.openblas {
                    // reference DGESV factors A even for NRHS = 0; OpenBLAS 0.3.21 returns
                    // at once without touching A or IPIV
                    continue;
                }
                let a0 = Mat::random(&mut rng, n, n, 2);
                let x = Mat::random(&mut rng, n, nrhs, 0);
                let a0s = Mat::from_fn(n, n, 0, |i, j| a0.get(i, j));
                let bb = a0s.mul(&x);
                let mut a = a0.clone();
                let mut b = Mat::from_fn(n, nrhs, 1, |i, j| bb.get(i, j));
                let (ipiv, info) = be.dgesv(&mut a, &mut b);
                assert_eq!(info, 0, "{} gesv n={n}", be.name);
                assert!(a.padding_intact() && b.padding_intact());
                // P A = L U
                let pa = apply_ipiv(&a0s, &ipiv);
                let lu = lu_product(&Mat::from_fn(n, n, 0, |i, j| a.get(i, j)));
                assert!(
                    pa.max_diff(&lu) < 1e-12 * (n as f64 + 1.0),
                    "{} gesv n={n}: PA != LU ({})",
                    be.name,
                    pa.max_diff(&lu)
                );
                // partial pivoting: |L| <= 1
                for j in 0..n {
                    for i in j + 1..n {
                        assert!(a.get(i, j).abs() <= 1.0 + 1e-15);
                    }
                }
                let got = Mat::from_fn(n, nrhs, 0, |i, j| b.get(i, j));
                assert!(
                    got.max_diff(&x) < 1e-8,
                    "{} gesv n={n} nrhs={nrhs}: {}",
                    be.name,
                    got.max_diff(&x)
                );
            }
        }
    }
}

#[test]
fn gesv_singular_matrices() {
    for be in backends() {
        // exactly singular: third column zero -> U(3,3) = 0, B untouched
        let a0 = Mat::from_fn(4, 4, 1, |i, j| {
            if j == 2 {
                0.0
            } else {
                [
                    [2.0, 1.0, 0.0, 1.0],
                    [4.0, 3.0, 0.0, 1.0],
                    [8.0, 7.0, 0.0, 9.0],
                    [6.0, 7.0, 0.0, 8.0],
                ][i][j]
            }
        });
        let mut a = a0.clone();
        let b0 = Mat::from_fn(4, 2, 0, |i, j| (i + j) as f64);
        let mut b = b0.clone();
        let (ipiv, info) = be.dgesv(&mut a, &mut b);
        assert_eq!(info, 3, "{}", be.name);
        assert!(b.same_bits(&b0), "{}: B modified although singular", be.name);
        // the factorization is still complete and valid, without NaN
        let a0s = Mat::from_fn(4, 4, 0, |i, j| a0.get(i, j));
        let lu = lu_product(&Mat::from_fn(4, 4, 0, |i, j| a.get(i, j)));
        assert!(apply_ipiv(&a0s, &ipiv).max_diff(&lu) < 1e-13, "{}", be.name);
        // zero matrix: INFO = 1, ipiv identity
        let mut a = Mat::zeros(3, 3);
        let mut b = Mat::zeros(3, 1);
        let (ipiv, info) = be.dgesv(&mut a, &mut b);
        assert_eq!(info, 1);
        assert_eq!(ipiv, vec![1, 2, 3]);
        assert!(a.a.iter().all(|&x| x == 0.0));
        // rank-deficient 1x1
        let mut a = Mat::zeros(1, 1);
        let mut b = Mat::eye(1);
        assert_eq!(be.dgesv(&mut a, &mut b).1, 1);
        // illegal arguments
        let mut a = Mat::eye(3);
        let mut b = Mat::zeros(3, 1);
        let mut ipiv = [0 as I; 3];
        let call = |n: I, nrhs: I, lda: I, ldb: I, a: &mut Mat, b: &mut Mat, ipiv: &mut [I]| {
            let mut info = 0;
            unsafe { (be.gesv)(&n, &nrhs, a.mptr(), &lda, ipiv.as_mut_ptr(), b.mptr(), &ldb, &mut info) };
            info
        };
        assert_eq!(call(-1, 1, 3, 3, &mut a, &mut b, &mut ipiv), -1);
        assert_eq!(call(3, -1, 3, 3, &mut a, &mut b, &mut ipiv), -2);
        assert_eq!(call(3, 1, 2, 3, &mut a, &mut b, &mut ipiv), -4);
        assert_eq!(call(3, 1, 3, 2, &mut a, &mut b, &mut ipiv), -7);
    }
}

// ------------------------------------------------------------------------------------
// SYEVR
// ------------------------------------------------------------------------------------

/// Checks ascending W, orthonormal Z, A Z = Z diag(W) for the computed pairs.
fn check_eig(a0: &Mat, w: &[f64], z: &Mat, tol: f64, what: &str) {
    let n = a0.n;
    let m = w.len();
    assert!(w.windows(2).all(|p| p[0] <= p[1]), "{what}: not ascending {w:?}");
    let zm = z.sub_cols(0, m);
    let zm = Mat::from_fn(n, m, 0, |i, j| zm.get(i, j));
    let scale = a0.max_abs().max(f64::MIN_POSITIVE);
    let a0s = Mat::from_fn(n, n, 0, |i, j| a0.get(i, j));
    let az = a0s.mul(&zm);
    let zw = Mat::from_fn(n, m, 0, |i, j| zm.get(i, j) * w[j]);
    assert!(
        az.max_diff(&zw) <= tol * scale,
        "{what}: A Z != Z W ({})",
        az.max_diff(&zw) / scale
    );
    assert!(zm.orth_err() <= tol, "{what}: Z not orthonormal ({})", zm.orth_err());
}

#[test]
fn syevr_all_eigenpairs_random_and_degenerate() {
    let mut rng = Rng::new(30);
    let mut cases: Vec<(String, Mat)> = Vec::new();
    for &n in &[0usize, 1, 2, 3, 4, 10, 50, 127, 128, 129, 160] {
        cases.push((format!("random n={n}"), Mat::random_sym(&mut rng, n, 2)));
    }
    cases.push((
        "identity".into(),
        Mat::from_fn(7, 7, 1, |i, j| if i == j { 1.0 } else { 0.0 }),
    ));
    cases.push(("zero".into(), Mat::zeros(6, 6)));
    cases.push((
        "repeated 1,1,1,2,2,5".into(),
        sym_with_spectrum(&mut rng, &[1.0, 1.0, 1.0, 2.0, 2.0, 5.0], 3),
    ));
    cases.push((
        "rank 2 of 9".into(),
        sym_with_spectrum(&mut rng, &[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 3.0, -2.0], 0),
    ));
    cases.push((
        "clustered".into(),
        sym_with_spectrum(&mut rng, &[1.0, 1.0 + 1e-14, 1.0 + 2e-14, 1.0 + 1e-10, -1.0], 1),
    ));
    let big: Vec<f64> = (0..140).map(|i| (i / 10) as f64).collect(); // multiplicity 10, D&C path
    cases.push(("multiplicity 10, n=140".into(), sym_with_spectrum(&mut rng, &big, 0)));
    cases.push(("tiny scale".into(), {
        let s = Mat::random_sym(&mut rng, 8, 0);
        Mat::from_fn(8, 8, 0, |i, j| s.get(i, j) * 1e-300)
    }));
    cases.push(("huge scale".into(), {
        let s = Mat::random_sym(&mut rng, 8, 0);
        Mat::from_fn(8, 8, 0, |i, j| s.get(i, j) * 1e300)
    }));

    for be in backends() {
        for (what, a0) in &cases {
            let n = a0.n;
            let reference = jacobi_eigenvalues(&Mat::from_fn(n, n, 0, |i, j| a0.get(i, j)));
            let scale = a0.max_abs().max(f64::MIN_POSITIVE);
            for &uplo in &[b'U', b'L', b'u'] {
                for &jobz in &[b'V', b'N', b'v'] {
                    let lower = uplo == b'L';
                    let mut a = a0.clone();
                    a.fill_strict(lower, f64::NAN); // the unreferenced triangle
                    let (m, w, z, info) = be.dsyevr(jobz, b'A', uplo, &mut a, 0.0, 0.0, 0, 0, 2);
                    let tag = format!("{} syevr {what} {}{}", be.name, jobz as char, uplo as char);
                    assert_eq!(info, 0, "{tag}");
                    assert_eq!(m as usize, n, "{tag}");
                    assert!(
                        max_vec_diff(&w, &reference) <= 1e-12 * scale * (n as f64).max(1.0),
                        "{tag}: {w:?} vs {reference:?}"
                    );
                    if jobz != b'N' {
                        check_eig(a0, &w, &z, 1e-12 * (n as f64).max(1.0), &tag);
                    }
                }
            }
        }
    }
}

/// Eigenvalues only at every order the small-matrix kernel serves (n ≤ 32, and 33 on faer's
/// path), on random, graded (entries 10^±6 apart) and wide-spectrum matrices: within
/// 1e-13·n·max|a_ij| of a Jacobi reference, identical for both triangles.
#[test]
fn syevr_eigenvalues_only_small_orders() {
    let mut rng = Rng::new(31);
    for be in backends() {
        for n in 1..=33usize {
            let r = Mat::random_sym(&mut rng, n, 1);
            let graded = Mat::from_fn(n, n, 0, |i, j| {
                r.get(i, j) * 10f64.powf(6.0 * (i as f64 / n as f64)) * 10f64.powf(6.0 * (j as f64 / n as f64))
            });
            let spectrum: Vec<f64> = (0..n)
                .map(|k| (-1f64).powi(k as i32) * 10f64.powi(k as i32 % 9 - 4))
                .collect();
            let wide = sym_with_spectrum(&mut rng, &spectrum, 0);
            for (what, a0) in [("random", &r), ("graded", &graded), ("wide spectrum", &wide)] {
                let plain = Mat::from_fn(n, n, 0, |i, j| a0.get(i, j));
                let reference = jacobi_eigenvalues(&plain);
                let scale = plain.max_abs();
                let mut by_triangle = Vec::new();
                for &uplo in &[b'U', b'L'] {
                    let mut a = plain.clone();
                    a.fill_strict(uplo == b'L', f64::NAN);
                    let (m, w, _, info) = be.dsyevr(b'N', b'A', uplo, &mut a, 0.0, 0.0, 0, 0, 0);
                    let tag = format!("{} syevr N {what} n={n} {}", be.name, uplo as char);
                    assert_eq!((info, m as usize), (0, n), "{tag}");
                    assert!(w.windows(2).all(|p| p[0] <= p[1]), "{tag}: not ascending");
                    let err = max_vec_diff(&w, &reference);
                    assert!(err <= 1e-13 * n as f64 * scale, "{tag}: error {:e} of {scale:e}", err);
                    by_triangle.push(w);
                }
                assert!(
                    max_vec_diff(&by_triangle[0], &by_triangle[1]) <= 1e-13 * n as f64 * scale,
                    "{what} n={n}: the triangles disagree"
                );
            }
        }
    }
}

#[test]
fn syevr_value_and_index_ranges() {
    let mut rng = Rng::new(31);
    let spectrum = [-3.0, -1.0, -1.0, 0.0, 0.5, 2.0, 2.0, 2.0, 7.0];
    let a0 = sym_with_spectrum(&mut rng, &spectrum, 1);
    for be in backends() {
        for &jobz in &[b'V', b'N'] {
            // RANGE = 'I'
            for (il, iu) in [(1, 9), (1, 1), (9, 9), (2, 3), (4, 8)] {
                let mut a = a0.clone();
                let (m, w, z, info) = be.dsyevr(jobz, b'I', b'U', &mut a, 0.0, 0.0, il, iu, 0);
                assert_eq!(info, 0);
                assert_eq!(m, iu - il + 1, "{} I {il}..{iu}", be.name);
                assert!(
                    max_vec_diff(&w, &spectrum[(il - 1) as usize..iu as usize]) < 1e-12,
                    "{}: {w:?}",
                    be.name
                );
                if jobz == b'V' {
                    check_eig(&a0, &w, &z, 1e-12, "syevr I");
                }
            }
            // RANGE = 'V': half-open (VL, VU]
            for (vl, vu, expect) in [
                (-10.0, 10.0, &spectrum[..]),
                (-1.5, 0.1, &spectrum[1..4]),
                (0.6, 1.5, &spectrum[5..5]),
                (-3.5, -0.9, &spectrum[0..3]),
                (1.9, 2.1, &spectrum[5..8]),
            ] {
                let mut a = a0.clone();
                let (m, w, z, info) = be.dsyevr(jobz, b'V', b'L', &mut a, vl, vu, 0, 0, 1);
                assert_eq!(info, 0);
                assert_eq!(m as usize, expect.len(), "{} V ({vl}, {vu}]: {w:?}", be.name);
                assert!(max_vec_diff(&w, expect) < 1e-12);
                if jobz == b'V' && m > 0 {
                    check_eig(&a0, &w, &z, 1e-12, "syevr V");
                }
            }
        }
        // n = 1 with a value range excluding / including the eigenvalue
        let mut a = Mat::from_fn(1, 1, 0, |_, _| 4.0);
        assert_eq!(be.dsyevr(b'V', b'V', b'U', &mut a, 4.0, 5.0, 0, 0, 0).0, 0);
        let mut a = Mat::from_fn(1, 1, 0, |_, _| 4.0);
        let (m, w, z, _) = be.dsyevr(b'V', b'V', b'U', &mut a, 3.0, 4.0, 0, 0, 0);
        assert_eq!((m, w[0], z.get(0, 0)), (1, 4.0, 1.0));
    }
}

#[test]
fn syevr_isuppz_and_workspace() {
    let mut rng = Rng::new(32);
    for be in backends() {
        // block diagonal: eigenvectors supported on their block
        let n = 6usize;
        let blk1 = sym_with_spectrum(&mut rng, &[1.0, 2.0, 3.0], 0);
        let blk2 = sym_with_spectrum(&mut rng, &[10.0, 20.0, 30.0], 0);
        let mut a = Mat::from_fn(n, n, 0, |i, j| {
            if i < 3 && j < 3 {
                blk1.get(i, j)
            } else if i >= 3 && j >= 3 {
                blk2.get(i - 3, j - 3)
            } else {
                0.0
            }
        });
        let ni = n as I;
        let (mut w, mut z) = (vec![0.0; n], Mat::zeros(n, n));
        let mut isuppz = vec![0 as I; 2 * n];
        let (mut m, mut info) = (0, 0);
        // minimum workspace (26 n, 10 n), no query
        let mut work = vec![0.0; 26 * n];
        let mut iwork = vec![0 as I; 10 * n];
        unsafe {
            (be.syevr)(
                &ch(b'V'),
                &ch(b'A'),
                &ch(b'U'),
                &ni,
                a.mptr(),
                &ni,
                &0.0,
                &0.0,
                &0,
                &0,
                &0.0,
                &mut m,
                w.as_mut_ptr(),
                z.mptr(),
                &ni,
                isuppz.as_mut_ptr(),
                work.as_mut_ptr(),
                &(26 * ni),
                iwork.as_mut_ptr(),
                &(10 * ni),
                &mut info,
            );
        }
        assert_eq!((info, m), (0, 6), "{}", be.name);
        assert!(max_vec_diff(&w, &[1.0, 2.0, 3.0, 10.0, 20.0, 30.0]) < 1e-12);
        for j in 0..n {
            let (lo, hi) = (isuppz[2 * j] as usize, isuppz[2 * j + 1] as usize);
            assert!(1 <= lo && lo <= hi && hi <= n, "{}: isuppz {isuppz:?}", be.name);
            for i in 0..n {
                if i + 1 < lo || i + 1 > hi {
                    assert!(z.get(i, j).abs() < 1e-13, "{}: isuppz excludes a nonzero", be.name);
                }
            }
            // the support of an eigenvector of one block stays in its block
            assert!(
                hi <= 3 || lo >= 4,
                "{}: isuppz {:?}",
                be.name,
                &isuppz[2 * j..2 * j + 2]
            );
        }
        // workspace query with only LIWORK = -1 is also a query
        let mut wq = [0.0];
        let mut iwq = [0 as I];
        info = 5;
        unsafe {
            (be.syevr)(
                &ch(b'N'),
                &ch(b'A'),
                &ch(b'L'),
                &ni,
                a.mptr(),
                &ni,
                &0.0,
                &0.0,
                &0,
                &0,
                &0.0,
                &mut m,
                w.as_mut_ptr(),
                z.mptr(),
                &1,
                isuppz.as_mut_ptr(),
                wq.as_mut_ptr(),
                &0,
                iwq.as_mut_ptr(),
                &-1,
                &mut info,
            );
        }
        assert_eq!(info, 0);
        assert!(
            wq[0] >= 26.0 * n as f64 && iwq[0] >= 10 * ni,
            "{}: {wq:?} {iwq:?}",
            be.name
        );
    }
}

#[test]
fn syevr_illegal_arguments() {
    for be in backends() {
        let n: I = 4;
        let a0 = Mat::eye(4);
        let mut w = vec![0.0; 4];
        let mut z = Mat::zeros(4, 4);
        let mut isuppz = vec![0 as I; 8];
        let mut work = vec![0.0; 200];
        let mut iwork = vec![0 as I; 100];
        let mut call = |jobz: u8,
                        range: u8,
                        uplo: u8,
                        n: I,
                        lda: I,
                        vl: f64,
                        vu: f64,
                        il: I,
                        iu: I,
                        ldz: I,
                        lwork: I,
                        liwork: I| {
            let mut a = a0.clone();
            let (mut m, mut info) = (0, 0);
            faer_lapack::take_last_error();
            unsafe {
                (be.syevr)(
                    &ch(jobz),
                    &ch(range),
                    &ch(uplo),
                    &n,
                    a.mptr(),
                    &lda,
                    &vl,
                    &vu,
                    &il,
                    &iu,
                    &0.0,
                    &mut m,
                    w.as_mut_ptr(),
                    z.mptr(),
                    &ldz,
                    isuppz.as_mut_ptr(),
                    work.as_mut_ptr(),
                    &lwork,
                    iwork.as_mut_ptr(),
                    &liwork,
                    &mut info,
                );
            }
            if info < 0 {
                assert!(a.same_bits(&a0), "{}: A modified on illegal argument {info}", be.name);
                if be.observable_xerbla {
                    assert_eq!(faer_lapack::take_last_error(), Some(("DSYEVR", -info)));
                }
            }
            info
        };
        assert_eq!(call(b'X', b'A', b'U', n, 4, 0.0, 0.0, 0, 0, 4, 200, 100), -1);
        assert_eq!(call(b'V', b'X', b'U', n, 4, 0.0, 0.0, 0, 0, 4, 200, 100), -2);
        assert_eq!(call(b'V', b'A', b'X', n, 4, 0.0, 0.0, 0, 0, 4, 200, 100), -3);
        assert_eq!(call(b'V', b'A', b'U', -1, 4, 0.0, 0.0, 0, 0, 4, 200, 100), -4);
        assert_eq!(call(b'V', b'A', b'U', n, 3, 0.0, 0.0, 0, 0, 4, 200, 100), -6);
        assert_eq!(call(b'V', b'V', b'U', n, 4, 1.0, 1.0, 0, 0, 4, 200, 100), -8);
        assert_eq!(call(b'V', b'I', b'U', n, 4, 0.0, 0.0, 0, 2, 4, 200, 100), -9);
        assert_eq!(call(b'V', b'I', b'U', n, 4, 0.0, 0.0, 5, 5, 4, 200, 100), -9);
        assert_eq!(call(b'V', b'I', b'U', n, 4, 0.0, 0.0, 3, 2, 4, 200, 100), -10);
        assert_eq!(call(b'V', b'I', b'U', n, 4, 0.0, 0.0, 1, 5, 4, 200, 100), -10);
        assert_eq!(call(b'V', b'A', b'U', n, 4, 0.0, 0.0, 0, 0, 3, 200, 100), -15);
        assert_eq!(call(b'N', b'A', b'U', n, 4, 0.0, 0.0, 0, 0, 0, 200, 100), -15);
        assert_eq!(call(b'V', b'A', b'U', n, 4, 0.0, 0.0, 0, 0, 4, 103, 100), -18);
        assert_eq!(call(b'V', b'A', b'U', n, 4, 0.0, 0.0, 0, 0, 4, 200, 39), -20);
        // legal: LDZ = 1 with JOBZ = 'N'; minimum workspaces; IL = 1, IU = 0 for N = 0
        assert_eq!(call(b'N', b'A', b'U', n, 4, 0.0, 0.0, 0, 0, 1, 104, 40), 0);
        assert_eq!(call(b'V', b'I', b'U', 0, 1, 0.0, 0.0, 1, 0, 1, 1, 1), 0);
    }
}

// ------------------------------------------------------------------------------------
// GESDD / GESVD
// ------------------------------------------------------------------------------------

fn svd_cases(rng: &mut Rng) -> Vec<(String, Mat)> {
    let mut cases = Vec::new();
    for &(m, n) in &[
        (0, 0),
        (0, 3),
        (3, 0),
        (1, 1),
        (1, 5),
        (5, 1),
        (5, 5),
        (8, 3),
        (3, 8),
        (40, 7),
        (7, 40),
        (30, 30),
        (130, 129),
        (20, 150),
    ] {
        cases.push((format!("random {m}x{n}"), Mat::random(rng, m, n, 2)));
    }
    cases.push((
        "rank 2 of 6x5".into(),
        mat_with_singular_values(rng, 6, 5, &[3.0, 1.0, 0.0, 0.0, 0.0], 1),
    ));
    cases.push((
        "rank 1 of 4x9".into(),
        mat_with_singular_values(rng, 4, 9, &[2.0, 0.0, 0.0, 0.0], 0),
    ));
    cases.push((
        "repeated 2,2,2,1".into(),
        mat_with_singular_values(rng, 7, 4, &[2.0, 2.0, 2.0, 1.0], 2),
    ));
    cases.push(("zero 4x3".into(), Mat::zeros(4, 3)));
    cases.push(("tiny scale".into(), {
        let s = Mat::random(rng, 6, 4, 0);
        Mat::from_fn(6, 4, 0, |i, j| s.get(i, j) * 1e-290)
    }));
    cases.push(("huge scale".into(), {
        let s = Mat::random(rng, 4, 6, 0);
        Mat::from_fn(4, 6, 0, |i, j| s.get(i, j) * 1e290)
    }));
    cases
}

#[test]
fn gesdd_all_jobs() {
    let mut rng = Rng::new(40);
    let cases = svd_cases(&mut rng);
    for be in backends() {
        for (what, a0) in &cases {
            let (m, n) = (a0.m, a0.n);
            let mn = m.min(n);
            let reference = jacobi_singular_values(&Mat::from_fn(m, n, 0, |i, j| a0.get(i, j)));
            let scale = a0.max_abs().max(f64::MIN_POSITIVE);
            let tol = 1e-12 * (m.max(n) as f64).max(1.0);
            for &jobz in &[b'N', b'S', b'A', b'O'] {
                let tag = format!("{} gesdd {what} {}", be.name, jobz as char);
                let mut a = a0.clone();
                let (s, u, vt, info) = be.dgesdd(jobz, &mut a, 1);
                assert_eq!(info, 0, "{tag}");
                assert!(
                    max_vec_diff(&s, &reference) <= tol * scale,
                    "{tag}: {s:?} vs {reference:?}"
                );
                assert!(
                    a.padding_intact() && u.padding_intact() && vt.padding_intact(),
                    "{tag}: padding"
                );
                if mn == 0 {
                    continue;
                }
                match jobz {
                    b'S' | b'A' => {
                        check_svd(a0, &s, &u.sub_cols(0, mn), &vt.sub_rows(0, mn), tol, &tag);
                        if jobz == b'A' {
                            assert!(u.orth_err() <= tol && vt.t().orth_err() <= tol, "{tag}: full U/V");
                        }
                    }
                    b'O' => {
                        let a_out = Mat::from_fn(m, n, 0, |i, j| a.get(i, j));
                        if m >= n {
                            check_svd(a0, &s, &a_out.sub_cols(0, mn), &vt, tol, &tag);
                        } else {
                            check_svd(a0, &s, &u, &a_out.sub_rows(0, mn), tol, &tag);
                        }
                    }
                    _ => {}
                }
            }
        }
    }
}

/// Square SVDs at every order the one-sided Jacobi kernel serves (n ≤ 32, and 33 on faer's
/// path), both vector sets: random, graded (columns 10^±5 apart), condition 1e10, and rank
/// deficient (the kernel declines it, faer's path answers). Singular values within
/// 1e-13·n·max|a_ij| of a Jacobi reference, U Σ Vᵀ = A and orthonormal U, V to 1e-13·n.
#[test]
fn gesdd_gesvd_small_square_orders() {
    let mut rng = Rng::new(41);
    for be in backends() {
        for n in 1..=33usize {
            let r = Mat::random(&mut rng, n, n, 0);
            let graded = Mat::from_fn(n, n, 0, |i, j| {
                r.get(i, j) * 10f64.powf(10.0 * (j as f64 / n as f64) - 5.0)
            });
            let sv: Vec<f64> = (0..n)
                .map(|k| 10f64.powf(-10.0 * k as f64 / (n as f64 - 1.0).max(1.0)))
                .collect();
            let conditioned = mat_with_singular_values(&mut rng, n, n, &sv, 0);
            let deficient: Vec<f64> = (0..n).map(|k| if k + 1 < n { 1.0 + k as f64 } else { 0.0 }).collect();
            let deficient = mat_with_singular_values(&mut rng, n, n, &deficient, 0);
            for (what, a0) in [
                ("random", &r),
                ("graded", &graded),
                ("cond 1e10", &conditioned),
                ("rank n-1", &deficient),
            ] {
                let reference = jacobi_singular_values(a0);
                let scale = a0.max_abs();
                let tol = 1e-13 * n as f64;
                for (job, routine) in [(b'S', "gesdd"), (b'A', "gesdd"), (b'S', "gesvd"), (b'A', "gesvd")] {
                    let tag = format!("{} {routine} {job} {what} n={n}", be.name, job = job as char);
                    let mut a = a0.clone();
                    let (s, u, vt, info) = if routine == "gesdd" {
                        be.dgesdd(job, &mut a, 0)
                    } else {
                        be.dgesvd(job, job, &mut a, 0)
                    };
                    assert_eq!(info, 0, "{tag}");
                    assert!(
                        max_vec_diff(&s, &reference) <= tol * scale,
                        "{tag}: {s:?} vs {reference:?}"
                    );
                    check_svd(a0, &s, &u, &vt, tol, &tag);
                }
            }
        }
    }
}

#[test]
fn gesvd_all_job_combinations() {
    let mut rng = Rng::new(41);
    let cases = svd_cases(&mut rng);
    let jobs = [b'N', b'S', b'A', b'O'];
    for be in backends() {
        for (what, a0) in &cases {
            let (m, n) = (a0.m, a0.n);
            let mn = m.min(n);
            let reference = jacobi_singular_values(&Mat::from_fn(m, n, 0, |i, j| a0.get(i, j)));
            let scale = a0.max_abs().max(f64::MIN_POSITIVE);
            let tol = 1e-12 * (m.max(n) as f64).max(1.0);
            for &ju in &jobs {
                for &jv in &jobs {
                    if ju == b'O' && jv == b'O' {
                        continue;
                    }
                    let tag = format!("{} gesvd {what} {}{}", be.name, ju as char, jv as char);
                    let mut a = a0.clone();
                    let (s, u, vt, info) = be.dgesvd(ju, jv, &mut a, 2);
                    assert_eq!(info, 0, "{tag}");
                    assert!(
                        max_vec_diff(&s, &reference) <= tol * scale,
                        "{tag}: {s:?} vs {reference:?}"
                    );
                    if mn == 0 {
                        continue;
                    }
                    let a_out = Mat::from_fn(m, n, 0, |i, j| a.get(i, j));
                    let uk = match ju {
                        b'S' | b'A' => Some(u.sub_cols(0, mn)),
                        b'O' => Some(a_out.sub_cols(0, mn)),
                        _ => None,
                    };
                    let vk = match jv {
                        b'S' | b'A' => Some(vt.sub_rows(0, mn)),
                        b'O' => Some(a_out.sub_rows(0, mn)),
                        _ => None,
                    };
                    if let Some(uk) = &uk {
                        assert!(uk.orth_err() <= tol, "{tag}: U");
                        // A^T u_j = s_j v_j  =>  |A^T u_j| = s_j
                        // (on A / scale, so that squares neither underflow nor overflow)
                        let atu = Mat::from_fn(m, n, 0, |i, j| a0.get(i, j) / scale).t().mul(uk);
                        for j in 0..mn {
                            let nr: f64 = (0..n).map(|i| atu.get(i, j).powi(2)).sum::<f64>().sqrt();
                            assert!(
                                (nr - s[j] / scale).abs() <= tol,
                                "{tag}: |A^T u_{j}| = {nr} vs {}",
                                s[j] / scale
                            );
                        }
                    }
                    if let Some(vk) = &vk {
                        assert!(vk.t().orth_err() <= tol, "{tag}: V");
                    }
                    if let (Some(uk), Some(vk)) = (&uk, &vk) {
                        check_svd(a0, &s, uk, vk, tol, &tag);
                    }
                    if ju == b'A' {
                        assert!(u.orth_err() <= tol, "{tag}: full U");
                    }
                    if jv == b'A' {
                        assert!(vt.t().orth_err() <= tol, "{tag}: full V");
                    }
                }
            }
        }
    }
}

#[test]
fn svd_workspace_and_illegal_arguments() {
    let mut rng = Rng::new(42);
    for be in backends() {
        for &(m, n) in &[(6usize, 4usize), (4, 6), (30, 3), (3, 30)] {
            let (mi, ni) = (m as I, n as I);
            let mn = m.min(n);
            let a0 = Mat::random(&mut rng, m, n, 0);
            let mut s = vec![0.0; mn];
            let mut u = Mat::zeros(m, m);
            let mut vt = Mat::zeros(n, n);
            let mut iwork = vec![0 as I; 8 * mn];
            // GESDD with the documented minimum workspace for each JOBZ, no query
            let (mx, mnf) = (m.max(n), mn);
            for (jobz, lw) in [
                (b'N', 3 * mnf + mx.max(7 * mnf)),
                (b'S', 4 * mnf * mnf + 7 * mnf),
                (b'A', 4 * mnf * mnf + 6 * mnf + mx),
                (b'O', 3 * mnf + mx.max(5 * mnf * mnf + 4 * mnf)),
            ] {
                let mut a = a0.clone();
                let mut work = vec![0.0; lw];
                let mut info = 0;
                unsafe {
                    (be.gesdd)(
                        &ch(jobz),
                        &mi,
                        &ni,
                        a.mptr(),
                        &mi,
                        s.as_mut_ptr(),
                        u.mptr(),
                        &mi,
                        vt.mptr(),
                        &ni,
                        work.as_mut_ptr(),
                        &(lw as I),
                        iwork.as_mut_ptr(),
                        &mut info,
                    )
                };
                assert_eq!(info, 0, "{} gesdd {m}x{n} {} lwork={lw}", be.name, jobz as char);
                assert!(max_vec_diff(&s, &jacobi_singular_values(&a0)) < 1e-12);
            }
            // GESVD with the documented minimum max(3 mn + mx, 5 mn)
            for (ju, jv) in [(b'N', b'N'), (b'S', b'S'), (b'A', b'A'), (b'O', b'N'), (b'N', b'O')] {
                let lw = (3 * mn + m.max(n)).max(5 * mn);
                let mut a = a0.clone();
                let mut work = vec![0.0; lw];
                let mut info = 0;
                unsafe {
                    (be.gesvd)(
                        &ch(ju),
                        &ch(jv),
                        &mi,
                        &ni,
                        a.mptr(),
                        &mi,
                        s.as_mut_ptr(),
                        u.mptr(),
                        &mi,
                        vt.mptr(),
                        &ni,
                        work.as_mut_ptr(),
                        &(lw as I),
                        &mut info,
                    )
                };
                assert_eq!(info, 0, "{} gesvd {m}x{n} {}{}", be.name, ju as char, jv as char);
                assert!(max_vec_diff(&s, &jacobi_singular_values(&a0)) < 1e-12);
            }
        }

        // illegal arguments
        let a0 = Mat::random(&mut rng, 5, 3, 0);
        let mut s = vec![0.0; 3];
        let mut u = Mat::zeros(5, 5);
        let mut vt = Mat::zeros(3, 3);
        let mut work = vec![0.0; 1000];
        let mut iwork = vec![0 as I; 24];
        let mut dd = |jobz: u8, m: I, n: I, lda: I, ldu: I, ldvt: I, lwork: I| {
            let mut a = a0.clone();
            let mut info = 0;
            faer_lapack::take_last_error();
            unsafe {
                (be.gesdd)(
                    &ch(jobz),
                    &m,
                    &n,
                    a.mptr(),
                    &lda,
                    s.as_mut_ptr(),
                    u.mptr(),
                    &ldu,
                    vt.mptr(),
                    &ldvt,
                    work.as_mut_ptr(),
                    &lwork,
                    iwork.as_mut_ptr(),
                    &mut info,
                )
            };
            if info < 0 && info != -4 && be.observable_xerbla {
                assert_eq!(faer_lapack::take_last_error(), Some(("DGESDD", -info)));
            }
            info
        };
        assert_eq!(dd(b'X', 5, 3, 5, 5, 3, 1000), -1);
        assert_eq!(dd(b'S', -1, 3, 5, 5, 3, 1000), -2);
        assert_eq!(dd(b'S', 5, -1, 5, 5, 3, 1000), -3);
        assert_eq!(dd(b'S', 5, 3, 4, 5, 3, 1000), -5);
        assert_eq!(dd(b'S', 5, 3, 5, 4, 3, 1000), -8);
        assert_eq!(dd(b'N', 5, 3, 5, 0, 3, 1000), -8);
        assert_eq!(dd(b'N', 5, 3, 5, 1, 1, 1000), 0);
        assert_eq!(dd(b'S', 5, 3, 5, 5, 2, 1000), -10);
        assert_eq!(dd(b'A', 5, 3, 5, 5, 2, 1000), -10);
        assert_eq!(dd(b'O', 5, 3, 5, 1, 2, 1000), -10);
        assert_eq!(dd(b'O', 5, 3, 5, 1, 3, 1000), 0);
        assert_eq!(dd(b'S', 5, 3, 5, 5, 3, 1), -12);
        let mut sv = |ju: u8, jv: u8, m: I, n: I, lda: I, ldu: I, ldvt: I, lwork: I| {
            let mut a = a0.clone();
            let mut info = 0;
            unsafe {
                (be.gesvd)(
                    &ch(ju),
                    &ch(jv),
                    &m,
                    &n,
                    a.mptr(),
                    &lda,
                    s.as_mut_ptr(),
                    u.mptr(),
                    &ldu,
                    vt.mptr(),
                    &ldvt,
                    work.as_mut_ptr(),
                    &lwork,
                    &mut info,
                )
            };
            info
        };
        assert_eq!(sv(b'X', b'N', 5, 3, 5, 5, 3, 1000), -1);
        assert_eq!(sv(b'N', b'X', 5, 3, 5, 5, 3, 1000), -2);
        assert_eq!(sv(b'O', b'O', 5, 3, 5, 5, 3, 1000), -2);
        assert_eq!(sv(b'N', b'N', -1, 3, 5, 5, 3, 1000), -3);
        assert_eq!(sv(b'N', b'N', 5, -1, 5, 5, 3, 1000), -4);
        assert_eq!(sv(b'N', b'N', 5, 3, 4, 5, 3, 1000), -6);
        assert_eq!(sv(b'S', b'N', 5, 3, 5, 4, 3, 1000), -9);
        assert_eq!(sv(b'N', b'A', 5, 3, 5, 1, 2, 1000), -11);
        assert_eq!(sv(b'N', b'S', 5, 3, 5, 1, 2, 1000), -11);
        assert_eq!(sv(b'S', b'S', 5, 3, 5, 5, 3, 3), -13);

        // NaN input to GESDD: INFO = -4 (LAPACK 3.12), nothing else reported
        let mut a = a0.clone();
        a.set(2, 1, f64::NAN);
        let mut info = 0;
        unsafe {
            (be.gesdd)(
                &ch(b'S'),
                &5,
                &3,
                a.mptr(),
                &5,
                s.as_mut_ptr(),
                u.mptr(),
                &5,
                vt.mptr(),
                &3,
                work.as_mut_ptr(),
                &1000,
                iwork.as_mut_ptr(),
                &mut info,
            )
        };
        assert_eq!(info, -4, "{}", be.name);
    }
}

// ------------------------------------------------------------------------------------
// Single precision
// ------------------------------------------------------------------------------------

#[test]
fn single_precision_lapack() {
    let mut rng = Rng::new(50);
    for be in [&OURS32, &SYS32] {
        let n = 12usize;
        let ni = n as I;
        let a64 = Mat::random_spd(&mut rng, n, 0);
        let a: Vec<f32> = a64.a.iter().map(|&x| x as f32).collect();
        // SPOTRF + SPOTRS
        let mut f = a.clone();
        let mut info = 0;
        unsafe { (be.potrf)(&ch(b'L'), &ni, f.as_mut_ptr(), &ni, &mut info) };
        assert_eq!(info, 0);
        let mut b: Vec<f32> = (0..n).map(|i| i as f32).collect();
        unsafe { (be.potrs)(&ch(b'L'), &ni, &1, f.as_ptr(), &ni, b.as_mut_ptr(), &ni, &mut info) };
        for i in 0..n {
            let r: f32 = (0..n).map(|j| a[i + j * n] * b[j]).sum();
            assert!((r - i as f32).abs() < 1e-3, "{}", be.name);
        }
        // SGESV
        let mut lu = a.clone();
        let mut x: Vec<f32> = (0..n).map(|i| i as f32).collect();
        let mut ipiv = vec![0 as I; n];
        unsafe {
            (be.gesv)(
                &ni,
                &1,
                lu.as_mut_ptr(),
                &ni,
                ipiv.as_mut_ptr(),
                x.as_mut_ptr(),
                &ni,
                &mut info,
            )
        };
        assert_eq!(info, 0);
        assert!(
            max_vec_diff(
                &x.iter().map(|&v| v as f64).collect::<Vec<_>>(),
                &b.iter().map(|&v| v as f64).collect::<Vec<_>>()
            ) < 1e-3
        );
        // SSYEVR
        let reference = jacobi_eigenvalues(&a64);
        let mut aa = a.clone();
        let (mut m, mut w, mut z, mut isuppz) = (0, vec![0.0f32; n], vec![0.0f32; n * n], vec![0 as I; 2 * n]);
        let (mut wq, mut iwq) = ([0.0f32], [0 as I]);
        unsafe {
            (be.syevr)(
                &ch(b'V'),
                &ch(b'A'),
                &ch(b'U'),
                &ni,
                aa.as_mut_ptr(),
                &ni,
                &0.0,
                &0.0,
                &0,
                &0,
                &0.0,
                &mut m,
                w.as_mut_ptr(),
                z.as_mut_ptr(),
                &ni,
                isuppz.as_mut_ptr(),
                wq.as_mut_ptr(),
                &-1,
                iwq.as_mut_ptr(),
                &-1,
                &mut info,
            )
        };
        let mut work = vec![0.0f32; wq[0] as usize];
        let mut iwork = vec![0 as I; iwq[0] as usize];
        unsafe {
            (be.syevr)(
                &ch(b'V'),
                &ch(b'A'),
                &ch(b'U'),
                &ni,
                aa.as_mut_ptr(),
                &ni,
                &0.0,
                &0.0,
                &0,
                &0,
                &0.0,
                &mut m,
                w.as_mut_ptr(),
                z.as_mut_ptr(),
                &ni,
                isuppz.as_mut_ptr(),
                work.as_mut_ptr(),
                &(work.len() as I),
                iwork.as_mut_ptr(),
                &(iwork.len() as I),
                &mut info,
            )
        };
        assert_eq!((info, m), (0, ni));
        for (x, r) in w.iter().zip(&reference) {
            assert!(((*x as f64) - r).abs() < 1e-4 * r.abs().max(1.0), "{}", be.name);
        }
        // SGESDD and SGESVD on a 9x5
        let (mm, nn) = (9usize, 5usize);
        let g64 = Mat::random(&mut rng, mm, nn, 0);
        let g: Vec<f32> = g64.a.iter().map(|&x| x as f32).collect();
        let sref = jacobi_singular_values(&g64);
        let (mi, nni) = (mm as I, nn as I);
        for dd in [true, false] {
            let mut ga = g.clone();
            let mut s = vec![0.0f32; nn];
            let mut u = vec![0.0f32; mm * nn];
            let mut vt = vec![0.0f32; nn * nn];
            let mut work = vec![0.0f32; 1000];
            let mut iwork = vec![0 as I; 8 * nn];
            if dd {
                unsafe {
                    (be.gesdd)(
                        &ch(b'S'),
                        &mi,
                        &nni,
                        ga.as_mut_ptr(),
                        &mi,
                        s.as_mut_ptr(),
                        u.as_mut_ptr(),
                        &mi,
                        vt.as_mut_ptr(),
                        &nni,
                        work.as_mut_ptr(),
                        &1000,
                        iwork.as_mut_ptr(),
                        &mut info,
                    )
                };
            } else {
                unsafe {
                    (be.gesvd)(
                        &ch(b'S'),
                        &ch(b'S'),
                        &mi,
                        &nni,
                        ga.as_mut_ptr(),
                        &mi,
                        s.as_mut_ptr(),
                        u.as_mut_ptr(),
                        &mi,
                        vt.as_mut_ptr(),
                        &nni,
                        work.as_mut_ptr(),
                        &1000,
                        &mut info,
                    )
                };
            }
            assert_eq!(info, 0);
            for (x, r) in s.iter().zip(&sref) {
                assert!(((*x as f64) - r).abs() < 1e-5, "{}", be.name);
            }
            for i in 0..mm {
                for j in 0..nn {
                    let rec: f32 = (0..nn).map(|l| u[i + l * mm] * s[l] * vt[l + j * nn]).sum();
                    assert!((rec - g[i + j * mm]).abs() < 1e-5, "{}", be.name);
                }
            }
        }
    }
}

#[test]
fn internal_panics_do_not_cross_the_boundary() {
    // the guard used around every body: a panic is caught, reported, and flagged
    let ok = faer_lapack::util::guard("TEST", || panic!("boom"));
    assert!(!ok);
    assert_eq!(
        faer_lapack::take_last_error(),
        Some(("TEST", faer_lapack::INTERNAL_ERROR))
    );
    assert!(faer_lapack::util::guard("TEST", || {}));
}

#[test]
fn huge_dimensions_in_workspace_queries_never_abort() {
    // Sizes whose scratch requirements overflow usize inside faer: the query either
    // answers or reports INFO = INTERNAL_ERROR; it must never unwind into the caller.
    let big = I::MAX;
    let mut wq = [0.0f64];
    let mut iwq = [0 as I];
    let (mut m, mut info) = (0, 0);
    let mut dummy = [0.0f64; 1];
    let mut idummy = [0 as I; 2];
    unsafe {
        (OURS.syevr)(
            &ch(b'V'),
            &ch(b'A'),
            &ch(b'U'),
            &big,
            dummy.as_mut_ptr(),
            &big,
            &0.0,
            &0.0,
            &0,
            &0,
            &0.0,
            &mut m,
            dummy.as_mut_ptr(),
            dummy.as_mut_ptr(),
            &big,
            idummy.as_mut_ptr(),
            wq.as_mut_ptr(),
            &-1,
            iwq.as_mut_ptr(),
            &-1,
            &mut info,
        );
    }
    assert!(info == 0 || info == faer_lapack::INTERNAL_ERROR, "{info}");
    for jobz in [b'A', b'S', b'O', b'N'] {
        unsafe {
            (OURS.gesdd)(
                &ch(jobz),
                &big,
                &big,
                dummy.as_mut_ptr(),
                &big,
                dummy.as_mut_ptr(),
                dummy.as_mut_ptr(),
                &big,
                dummy.as_mut_ptr(),
                &big,
                wq.as_mut_ptr(),
                &-1,
                idummy.as_mut_ptr(),
                &mut info,
            );
        }
        assert!(info == 0 || info == faer_lapack::INTERNAL_ERROR, "{info}");
        unsafe {
            (OURS.gesvd)(
                &ch(jobz),
                &ch(b'N'),
                &big,
                &big,
                dummy.as_mut_ptr(),
                &big,
                dummy.as_mut_ptr(),
                dummy.as_mut_ptr(),
                &big,
                dummy.as_mut_ptr(),
                &big,
                wq.as_mut_ptr(),
                &-1,
                &mut info,
            );
        }
        assert!(info == 0 || info == faer_lapack::INTERNAL_ERROR, "{info}");
    }
}

//! LAPACK drivers: POTRF, POTRS, GESV, SYEVR, GESDD, GESVD.
//!
//! Argument checks, their order, workspace minimums and the quick returns follow
//! reference LAPACK (3.12); illegal arguments set `INFO = -i` and call [`xerbla`].
//! Workspace queries (`LWORK = -1`, and `LIWORK = -1` for SYEVR) return the size that
//! lets faer run entirely inside the caller's WORK array; a smaller (but legal) WORK
//! is accepted and the scratch memory is then taken from the heap.

use std::ffi::c_char;

use crate::small;

use faer::diag::DiagMut;
use faer::dyn_stack::StackReq;
use faer::linalg::cholesky::llt::factor as llt;
use faer::linalg::evd::{self, ComputeEigenvectors};
use faer::linalg::lu::partial_pivoting::factor as plu;
use faer::linalg::svd::{self, ComputeSvdVectors};
use faer::linalg::triangular_solve as trsolve;
use faer::linalg::{temp_mat_scratch, temp_mat_zeroed};
use faer::mat::AsMatMut;
use faer::reborrow::*;
use faer::{ColMut, MatMut, Par};

use crate::util::*;

#[inline]
fn diag_mut<'a, T>(p: *mut T, n: usize) -> DiagMut<'a, T> {
    let p = if n == 0 {
        core::ptr::NonNull::dangling().as_ptr()
    } else {
        p
    };
    unsafe { ColMut::from_raw_parts_mut(p, n, 1).as_diagonal_mut() }
}

/// Writes `info` unless the pointer is null (then there is nowhere to report it).
#[inline]
unsafe fn set_info(info: *mut Int, v: Int) {
    if !info.is_null() {
        unsafe { info.write(v) }
    }
}

/// INFO and XERBLA for the outcome of a routine body run by [`outer`].
fn report(name: &'static str, info: *mut Int, r: Result<(), Int>) {
    match r {
        Ok(()) => {}
        // a panic, already reported by the guard
        Err(pos) if pos == -INTERNAL_ERROR => unsafe { set_info(info, INTERNAL_ERROR) },
        Err(pos) => {
            unsafe { set_info(info, -pos) };
            xerbla(name, pos);
        }
    }
}

// ---------------------------------------------------------------------------------------
// POTRF / POTRS
// ---------------------------------------------------------------------------------------

/// Cholesky factorization `A = U^T U` (`uplo = 'U'`) or `A = L L^T` (`'L'`), in place.
/// Only the `uplo` triangle is referenced; the other one is left untouched.
/// `INFO = i > 0`: the leading minor of order `i` is not positive (or is NaN).
pub unsafe fn potrf<T: Scalar>(
    name: &'static str,
    uplo: *const c_char,
    n: *const Int,
    a: *mut T,
    lda: *const Int,
    info: *mut Int,
) {
    let r = outer(name, || unsafe {
        (|| -> Result<(), Int> {
            nonnull(info, true, 5)?;
            let u = char_arg(uplo, 1)?;
            let lower = lsame(u, b'L');
            if !lower && !lsame(u, b'U') {
                return Err(1);
            }
            let n = arg(n, 2)?;
            if n < 0 {
                return Err(2);
            }
            let lda = arg(lda, 4)?;
            if lda < max1(n) {
                return Err(4);
            }
            info.write(0);
            if n == 0 {
                return Ok(());
            }
            nonnull(a, true, 3)?;
            let n = n as usize;
            let ok = guard(name, || {
                let m = mat_mut(a, n, n, lda as usize);
                // Work on the lower triangle of `l` (= A, or A^T for 'U').
                let mut l = if lower { m } else { m.transpose_mut() };
                // faer uses the strictly upper part as scratch for large matrices; LAPACK
                // promises not to touch it, so save and restore it.
                let mut saved = Vec::with_capacity(n * (n - 1) / 2);
                for j in 1..n {
                    for i in 0..j {
                        saved.push(l[(i, j)]);
                    }
                }
                let par = par_for(n as f64 * n as f64 * n as f64 / 3.0);
                let params = Default::default();
                let mut mem = faer::dyn_stack::MemBuffer::new(llt::cholesky_in_place_scratch::<T>(n, par, params));
                let res = llt::cholesky_in_place(
                    l.rb_mut(),
                    Default::default(),
                    par,
                    faer::dyn_stack::MemStack::new(&mut mem),
                    params,
                );
                let mut it = saved.into_iter();
                for j in 1..n {
                    for i in 0..j {
                        l[(i, j)] = it.next().unwrap();
                    }
                }
                let v = match res {
                    Ok(_) => 0,
                    Err(llt::LltError::NonPositivePivot { index }) => index as Int + 1,
                };
                info.write(v);
            });
            if !ok {
                info.write(INTERNAL_ERROR);
            }
            Ok(())
        })()
    });
    report(name, info, r);
}

/// Solves `A X = B` with the factor computed by POTRF.
#[allow(clippy::too_many_arguments)]
pub unsafe fn potrs<T: Scalar>(
    name: &'static str,
    uplo: *const c_char,
    n: *const Int,
    nrhs: *const Int,
    a: *const T,
    lda: *const Int,
    b: *mut T,
    ldb: *const Int,
    info: *mut Int,
) {
    let r = outer(name, || unsafe {
        (|| -> Result<(), Int> {
            nonnull(info, true, 8)?;
            let u = char_arg(uplo, 1)?;
            let lower = lsame(u, b'L');
            if !lower && !lsame(u, b'U') {
                return Err(1);
            }
            let n = arg(n, 2)?;
            if n < 0 {
                return Err(2);
            }
            let nrhs = arg(nrhs, 3)?;
            if nrhs < 0 {
                return Err(3);
            }
            let lda = arg(lda, 5)?;
            if lda < max1(n) {
                return Err(5);
            }
            let ldb = arg(ldb, 7)?;
            if ldb < max1(n) {
                return Err(7);
            }
            info.write(0);
            if n == 0 || nrhs == 0 {
                return Ok(());
            }
            nonnull(a, true, 4)?;
            nonnull(b, true, 6)?;
            let (n, nrhs) = (n as usize, nrhs as usize);
            let ok = guard(name, || {
                let m = mat_ref(a, n, n, lda as usize);
                let l = if lower { m } else { m.transpose() };
                let mut bm = mat_mut(b, n, nrhs, ldb as usize);
                let par = par_for(2.0 * n as f64 * n as f64 * nrhs as f64);
                trsolve::solve_lower_triangular_in_place(l, bm.rb_mut(), par);
                trsolve::solve_upper_triangular_in_place(l.transpose(), bm, par);
            });
            if !ok {
                info.write(INTERNAL_ERROR);
            }
            Ok(())
        })()
    });
    report(name, info, r);
}

// ---------------------------------------------------------------------------------------
// GESV
// ---------------------------------------------------------------------------------------

/// Unblocked right-looking LU with partial pivoting, exactly LAPACK's xGETF2: the pivot is
/// the first entry of largest magnitude, a zero pivot column is neither swapped nor scaled.
/// Used only when faer's blocked LU met an exactly zero pivot (faer would divide by it).
fn getf2<T: Scalar>(mut a: MatMut<'_, T>, ipiv: &mut [Int]) -> Int {
    let (m, n) = (a.nrows(), a.ncols());
    let mut info = 0;
    let sfmin = T::SAFMIN;
    for j in 0..m.min(n) {
        let mut jp = j;
        let mut best = a[(j, j)].abs();
        for i in j + 1..m {
            let v = a[(i, j)].abs();
            if v > best {
                best = v;
                jp = i;
            }
        }
        ipiv[j] = jp as Int + 1;
        if a[(jp, j)] != T::ZERO {
            if jp != j {
                for c in 0..n {
                    let t = a[(j, c)];
                    a[(j, c)] = a[(jp, c)];
                    a[(jp, c)] = t;
                }
            }
            let p = a[(j, j)];
            if p.abs() >= sfmin {
                let r = T::ONE / p;
                for i in j + 1..m {
                    a[(i, j)] *= r;
                }
            } else {
                for i in j + 1..m {
                    a[(i, j)] /= p;
                }
            }
        } else if info == 0 {
            info = j as Int + 1;
        }
        for c in j + 1..n {
            let t = a[(j, c)];
            for i in j + 1..m {
                let l = a[(i, j)];
                a[(i, c)] -= l * t;
            }
        }
    }
    info
}

/// Solves `A X = B` by LU with partial pivoting: on exit `A = P L U` (unit `L` below the
/// diagonal, `U` on and above), `IPIV` as LAPACK's row interchanges (1-based), `B = X`.
/// `INFO = i > 0`: `U(i,i)` is exactly zero, the factorization is complete, `B` untouched.
#[allow(clippy::too_many_arguments)]
pub unsafe fn gesv<T: Scalar>(
    name: &'static str,
    n: *const Int,
    nrhs: *const Int,
    a: *mut T,
    lda: *const Int,
    ipiv: *mut Int,
    b: *mut T,
    ldb: *const Int,
    info: *mut Int,
) {
    let r = outer(name, || unsafe {
        (|| -> Result<(), Int> {
            nonnull(info, true, 8)?;
            let n = arg(n, 1)?;
            if n < 0 {
                return Err(1);
            }
            let nrhs = arg(nrhs, 2)?;
            if nrhs < 0 {
                return Err(2);
            }
            let lda = arg(lda, 4)?;
            if lda < max1(n) {
                return Err(4);
            }
            let ldb = arg(ldb, 7)?;
            if ldb < max1(n) {
                return Err(7);
            }
            info.write(0);
            if n == 0 {
                return Ok(());
            }
            nonnull(a, true, 3)?;
            nonnull(ipiv, true, 5)?;
            nonnull(b, nrhs > 0, 6)?;
            let (n, nrhs) = (n as usize, nrhs as usize);
            let ok = guard(name, || {
                let mut am = mat_mut(a, n, n, lda as usize);
                let ipiv = core::slice::from_raw_parts_mut(ipiv, n);
                let backup = am.rb().to_owned();
                let par = par_for(2.0 / 3.0 * n as f64 * n as f64 * n as f64);
                let params = Default::default();
                let mut perm = vec![0usize; n];
                let mut perm_inv = vec![0usize; n];
                let mut mem = faer::dyn_stack::MemBuffer::new(plu::lu_in_place_scratch::<usize, T>(n, n, par, params));
                plu::lu_in_place(
                    am.rb_mut(),
                    &mut perm,
                    &mut perm_inv,
                    par,
                    faer::dyn_stack::MemStack::new(&mut mem),
                    params,
                );
                // faer reports the permutation; recover the sequence of interchanges
                // (row i swapped with row ipiv[i] >= i, applied for i = 1..n).
                let mut cur: Vec<usize> = (0..n).collect();
                let mut pos: Vec<usize> = (0..n).collect();
                for i in 0..n {
                    let j = pos[perm[i]];
                    ipiv[i] = j as Int + 1;
                    let (ri, rj) = (cur[i], cur[j]);
                    cur.swap(i, j);
                    pos[ri] = j;
                    pos[rj] = i;
                }
                let mut v = 0;
                if (0..n).any(|i| am[(i, i)] == T::ZERO) {
                    am.copy_from(backup.as_ref());
                    v = getf2(am.rb_mut(), ipiv);
                }
                info.write(v);
                if v != 0 || nrhs == 0 {
                    return;
                }
                let mut bm = mat_mut(b, n, nrhs, ldb as usize);
                for i in 0..n {
                    let p = ipiv[i] as usize - 1;
                    if p != i {
                        for c in 0..nrhs {
                            let t = bm[(i, c)];
                            bm[(i, c)] = bm[(p, c)];
                            bm[(p, c)] = t;
                        }
                    }
                }
                let par = par_for(2.0 * n as f64 * n as f64 * nrhs as f64);
                let am = am.rb();
                trsolve::solve_unit_lower_triangular_in_place(am, bm.rb_mut(), par);
                trsolve::solve_upper_triangular_in_place(am, bm, par);
            });
            if !ok {
                info.write(INTERNAL_ERROR);
            }
            Ok(())
        })()
    });
    report(name, info, r);
}

// ---------------------------------------------------------------------------------------
// SYEVR
// ---------------------------------------------------------------------------------------

fn syevr_scratch<T: Scalar>(n: usize, wantz: bool, alleig: bool) -> (StackReq, Par) {
    let par = par_for(4.0 * n as f64 * n as f64 * n as f64);
    let jobz = if wantz {
        ComputeEigenvectors::Yes
    } else {
        ComputeEigenvectors::No
    };
    let evd_req = evd::self_adjoint_evd_scratch::<T>(n, jobz, par, Default::default());
    let z_tmp = if wantz && !alleig {
        temp_mat_scratch::<T>(n, n)
    } else {
        StackReq::EMPTY
    };
    (StackReq::all_of(&[z_tmp, evd_req]), par)
}

/// Symmetric eigenproblem: eigenvalues in ascending order in `W(1:M)` and, for
/// `JOBZ = 'V'`, orthonormal eigenvectors in the columns of `Z(:, 1:M)`.
///
/// `RANGE = 'A'` (all), `'V'` (eigenvalues in the half-open interval `(VL, VU]`) and `'I'`
/// (the `IL`-th through `IU`-th) are supported. `ABSTOL` is accepted but not used: faer's
/// tridiagonal QR / divide-and-conquer always converges to full accuracy (what LAPACK does
/// for `ABSTOL <= 0`). `ISUPPZ` receives the first and last nonzero row of each computed
/// eigenvector. `IWORK` is not used beyond returning `LIWORK`'s minimum in `IWORK(1)`.
/// The `UPLO` triangle of `A` is destroyed (scaled), as LAPACK allows.
/// `INFO = 1`: faer's eigensolver did not converge (LAPACK: "internal error").
#[allow(clippy::too_many_arguments)]
pub unsafe fn syevr<T: Scalar>(
    name: &'static str,
    jobz: *const c_char,
    range: *const c_char,
    uplo: *const c_char,
    n: *const Int,
    a: *mut T,
    lda: *const Int,
    vl: *const T,
    vu: *const T,
    il: *const Int,
    iu: *const Int,
    _abstol: *const T,
    m: *mut Int,
    w: *mut T,
    z: *mut T,
    ldz: *const Int,
    isuppz: *mut Int,
    work: *mut T,
    lwork: *const Int,
    iwork: *mut Int,
    liwork: *const Int,
    info: *mut Int,
) {
    let r = outer(name, || unsafe {
        (|| -> Result<(), Int> {
            nonnull(info, true, 21)?;
            let jz = char_arg(jobz, 1)?;
            let rg = char_arg(range, 2)?;
            let ul = char_arg(uplo, 3)?;
            let lower = lsame(ul, b'L');
            let wantz = lsame(jz, b'V');
            let alleig = lsame(rg, b'A');
            let valeig = lsame(rg, b'V');
            let indeig = lsame(rg, b'I');
            let lwork = arg(lwork, 18)?;
            let liwork = arg(liwork, 20)?;
            let lquery = lwork == -1 || liwork == -1;
            if !wantz && !lsame(jz, b'N') {
                return Err(1);
            }
            if !(alleig || valeig || indeig) {
                return Err(2);
            }
            if !lower && !lsame(ul, b'U') {
                return Err(3);
            }
            let n = arg(n, 4)?;
            if n < 0 {
                return Err(4);
            }
            let lda = arg(lda, 6)?;
            if lda < max1(n) {
                return Err(6);
            }
            let (mut vlv, mut vuv, mut ilv, mut iuv) = (T::ZERO, T::ZERO, 1, n);
            if valeig {
                vlv = arg(vl, 7)?;
                vuv = arg(vu, 8)?;
                // NaN bounds compare false, as in LAPACK
                if n > 0 && vuv <= vlv {
                    return Err(8);
                }
            } else if indeig {
                ilv = arg(il, 9)?;
                iuv = arg(iu, 10)?;
                if ilv < 1 || ilv > max1(n) {
                    return Err(9);
                }
                if iuv < n.min(ilv) || iuv > n {
                    return Err(10);
                }
            }
            let ldz = arg(ldz, 15)?;
            let (lwmin, liwmin) = if n <= 1 {
                (1, 1)
            } else {
                (n.saturating_mul(26), n.saturating_mul(10))
            };
            if ldz < 1 || (wantz && ldz < n) {
                return Err(15);
            }
            if lwork < lwmin && !lquery {
                return Err(18);
            }
            if liwork < liwmin && !lquery {
                return Err(20);
            }
            nonnull(work, true, 17)?;
            nonnull(iwork, true, 19)?;
            let nu = n as usize;
            // (faer's scratch formula computes n - 1: n = 0 needs nothing anyway)
            let (req, par) = if nu == 0 {
                (StackReq::EMPTY, Par::Seq)
            } else {
                syevr_scratch::<T>(nu, wantz, alleig)
            };
            let lwkopt = (lwmin as usize).max(req_elems::<T>(req));
            work.write(T::from_lwork(lwkopt));
            iwork.write(liwmin);
            info.write(0);
            if lquery {
                return Ok(());
            }
            nonnull(m, true, 12)?;
            m.write(0);
            if n == 0 {
                return Ok(());
            }
            nonnull(a, true, 5)?;
            nonnull(w, true, 13)?;
            nonnull(z, wantz, 14)?;
            nonnull(isuppz, wantz, 16)?;
            let n = nu;
            let ok = guard(name, || {
                let am = mat_mut(a, n, n, lda as usize);
                // lower triangle of `tri` = the referenced triangle of A
                let mut tri = if lower { am } else { am.transpose_mut() };

                // scale like LAPACK when the norm is outside [rmin, rmax]
                let smlnum = T::SAFMIN / T::PREC;
                let bignum = T::ONE / smlnum;
                let rmin = smlnum.sqrt();
                let rmax = bignum.sqrt().min_(T::ONE / T::SAFMIN.sqrt().sqrt());
                let mut anrm = T::ZERO;
                'outer: for j in 0..n {
                    for i in j..n {
                        let v = tri[(i, j)].abs();
                        if v.is_nan() {
                            anrm = v;
                            break 'outer;
                        }
                        if v > anrm {
                            anrm = v;
                        }
                    }
                }
                let mut sigma = T::ONE;
                if anrm > T::ZERO && anrm < rmin {
                    sigma = rmin / anrm;
                } else if anrm > rmax && anrm.is_finite() {
                    sigma = rmax / anrm;
                }
                if sigma != T::ONE {
                    for j in 0..n {
                        for i in j..n {
                            tri[(i, j)] *= sigma;
                        }
                    }
                }

                let lwork = lwork.max(0) as usize;
                // eigenvalues only of a small finite matrix: the unblocked scalar kernel
                let small = !wantz
                    && n <= small::SMALL_EIG
                    && anrm.is_finite()
                    && small::sym_eigenvalues(tri.rb(), core::slice::from_raw_parts_mut(w, n));
                let res = if small {
                    Ok((0, n))
                } else {
                    with_scratch(work, lwork, req, |stack| {
                        let wd = diag_mut(w, n);
                        if !wantz {
                            return evd::self_adjoint_evd(tri.rb(), wd, None, par, stack, Default::default())
                                .map(|_| (0usize, n));
                        }
                        let zfull = mat_mut(z, n, n, ldz as usize);
                        let (first, count) = if alleig {
                            evd::self_adjoint_evd(tri.rb(), wd, Some(zfull), par, stack, Default::default())?;
                            (0, n)
                        } else {
                            let (mut ztmp, stack) = temp_mat_zeroed::<T, _, _>(n, n, stack);
                            let mut ztmp = ztmp.as_mat_mut();
                            evd::self_adjoint_evd(tri.rb(), wd, Some(ztmp.rb_mut()), par, stack, Default::default())?;
                            let wv = core::slice::from_raw_parts_mut(w, n);
                            sort_ascending(wv, Some(ztmp.rb_mut()));
                            let (first, count) = select(wv, indeig, ilv, iuv, vlv * sigma, vuv * sigma);
                            let mut zout = mat_mut(z, n, count, ldz as usize);
                            zout.copy_from(ztmp.rb().subcols(first, count));
                            (first, count)
                        };
                        Ok((first, count))
                    })
                };
                let (first, count) = match res {
                    Ok(v) => v,
                    Err(_) => {
                        info.write(1);
                        return;
                    }
                };
                let wv = core::slice::from_raw_parts_mut(w, n);
                let (first, count) = if alleig {
                    let zm = if wantz {
                        Some(mat_mut(z, n, n, ldz as usize))
                    } else {
                        None
                    };
                    sort_ascending(wv, zm);
                    (first, count)
                } else if !wantz {
                    sort_ascending(wv, None);
                    select(wv, indeig, ilv, iuv, vlv * sigma, vuv * sigma)
                } else {
                    (first, count)
                };
                // compact the selected eigenvalues to W(1:M), undo the scaling
                for i in 0..count {
                    wv[i] = wv[first + i];
                    if sigma != T::ONE {
                        wv[i] /= sigma;
                    }
                }
                m.write(count as Int);
                if wantz {
                    let zm = mat_ref(z, n, count, ldz as usize);
                    let sup = core::slice::from_raw_parts_mut(isuppz, 2 * count);
                    for j in 0..count {
                        let col = zm.col(j);
                        let lo = (0..n).find(|&i| col[i] != T::ZERO).unwrap_or(0);
                        let hi = (0..n).rev().find(|&i| col[i] != T::ZERO).unwrap_or(0);
                        sup[2 * j] = lo as Int + 1;
                        sup[2 * j + 1] = hi as Int + 1;
                    }
                }
            });
            if !ok {
                info.write(INTERNAL_ERROR);
            }
            // faer may have used WORK as scratch; report the optimal size again
            work.write(T::from_lwork(lwkopt));
            iwork.write(liwmin);
            Ok(())
        })()
    });
    report(name, info, r);
}

trait MinExt {
    fn min_(self, other: Self) -> Self;
}
impl<T: Scalar> MinExt for T {
    fn min_(self, other: Self) -> Self {
        if other < self {
            other
        } else {
            self
        }
    }
}

/// faer returns ascending eigenvalues; this is a cheap guarantee of it (stable insertion
/// sort of the values, permuting the eigenvector columns along), a no-op when sorted.
fn sort_ascending<T: Scalar>(w: &mut [T], mut z: Option<MatMut<'_, T>>) {
    let n = w.len();
    for i in 1..n {
        let mut j = i;
        while j > 0 && w[j] < w[j - 1] {
            w.swap(j, j - 1);
            if let Some(z) = z.as_mut() {
                for r in 0..z.nrows() {
                    let t = z[(r, j)];
                    z[(r, j)] = z[(r, j - 1)];
                    z[(r, j - 1)] = t;
                }
            }
            j -= 1;
        }
    }
}

/// Range of selected eigenvalues in the sorted `w`: indices `il..=iu` (1-based) or the
/// values in `(vl, vu]`.
fn select<T: Scalar>(w: &[T], indeig: bool, il: Int, iu: Int, vl: T, vu: T) -> (usize, usize) {
    if indeig {
        let first = (il - 1) as usize;
        (first, (iu - il + 1).max(0) as usize)
    } else {
        let first = w.iter().position(|&x| x > vl).unwrap_or(w.len());
        let count = w[first..].iter().take_while(|&&x| x <= vu).count();
        (first, count)
    }
}

// ---------------------------------------------------------------------------------------
// GESDD / GESVD
// ---------------------------------------------------------------------------------------

#[derive(Copy, Clone, PartialEq, Eq, Debug)]
enum Vecs {
    /// not computed
    No,
    /// the first min(m, n) vectors, in U / VT
    Thin,
    /// all vectors, in U / VT
    Full,
    /// the first min(m, n) vectors, overwriting A
    Over,
}

impl Vecs {
    fn count(self, dim: usize, mn: usize) -> usize {
        match self {
            Vecs::No => 0,
            Vecs::Thin | Vecs::Over => mn,
            Vecs::Full => dim,
        }
    }
    fn faer(self, dim: usize, mn: usize) -> ComputeSvdVectors {
        match self.count(dim, mn) {
            0 => ComputeSvdVectors::No,
            c if c == mn => ComputeSvdVectors::Thin,
            _ => ComputeSvdVectors::Full,
        }
    }
}

fn svd_scratch<T: Scalar>(m: usize, n: usize, uv: Vecs, vv: Vecs) -> (StackReq, Par) {
    let mn = m.min(n);
    let par = par_for(8.0 * m as f64 * n as f64 * mn as f64);
    let req = StackReq::all_of(&[
        temp_mat_scratch::<T>(m, n),
        temp_mat_scratch::<T>(n, vv.count(n, mn)),
        svd::svd_scratch::<T>(m, n, uv.faer(m, mn), vv.faer(n, mn), par, Default::default()),
    ]);
    (req, par)
}

/// Shared body of GESDD and GESVD once the arguments are validated and `M, N > 0`.
/// Returns `false` if faer's SVD did not converge.
#[allow(clippy::too_many_arguments)]
unsafe fn svd_core<T: Scalar>(
    m: usize,
    n: usize,
    a: *mut T,
    lda: usize,
    s: *mut T,
    u: *mut T,
    ldu: usize,
    vt: *mut T,
    ldvt: usize,
    work: *mut T,
    lwork: usize,
    uv: Vecs,
    vv: Vecs,
) -> bool {
    let mn = m.min(n);
    let both = |x: Vecs| matches!(x, Vecs::Thin | Vecs::Full);
    if m == n && n <= small::SMALL_SVD && both(uv) && both(vv) {
        // a small square matrix in the safe range: one-sided Jacobi on a stack copy
        let ar = unsafe { mat_ref(a as *const T, n, n, lda) };
        let anrm = max_abs(ar);
        let smlnum = T::SAFMIN.sqrt() / T::PREC;
        if anrm.is_finite() && anrm >= smlnum && anrm <= T::ONE / smlnum {
            let sv = unsafe { core::slice::from_raw_parts_mut(s, n) };
            let (um, vtm) = unsafe { (mat_mut(u, n, n, ldu), mat_mut(vt, n, n, ldvt)) };
            if small::square_svd(ar, sv, um, vtm) {
                return true;
            }
        }
    }
    let (req, par) = svd_scratch::<T>(m, n, uv, vv);
    unsafe {
        with_scratch(work, lwork, req, |stack| {
            let (mut acopy, stack) = temp_mat_zeroed::<T, _, _>(m, n, stack);
            let mut acopy = acopy.as_mat_mut();
            acopy.copy_from(mat_ref(a as *const T, m, n, lda));

            // scale like LAPACK when max|a_ij| is outside [smlnum, bignum]
            let smlnum = T::SAFMIN.sqrt() / T::PREC;
            let bignum = T::ONE / smlnum;
            let anrm = max_abs(acopy.rb());
            let mut sigma = T::ONE;
            if anrm > T::ZERO && anrm < smlnum {
                sigma = smlnum / anrm;
            } else if anrm > bignum && anrm.is_finite() {
                sigma = bignum / anrm;
            }
            if sigma != T::ONE {
                scale_mat(acopy.rb_mut(), sigma);
            }

            let ucols = uv.count(m, mn);
            let vcols = vv.count(n, mn);
            let umat: Option<MatMut<'_, T>> = match uv {
                Vecs::No => None,
                Vecs::Thin | Vecs::Full => Some(mat_mut(u, m, ucols, ldu)),
                Vecs::Over => Some(mat_mut(a, m, mn, lda)),
            };
            let (mut vtmp, stack) = temp_mat_zeroed::<T, _, _>(n, vcols, stack);
            let mut vtmp = vtmp.as_mat_mut();
            let vmat = if vcols > 0 { Some(vtmp.rb_mut()) } else { None };
            let sd = diag_mut(s, mn);
            if svd::svd(acopy.rb(), sd, umat, vmat, par, stack, Default::default()).is_err() {
                return false;
            }
            match vv {
                Vecs::No => {}
                Vecs::Thin | Vecs::Full => {
                    mat_mut(vt, vcols, n, ldvt).copy_from(vtmp.rb().transpose());
                }
                Vecs::Over => {
                    mat_mut(a, mn, n, lda).copy_from(vtmp.rb().transpose());
                }
            }
            if sigma != T::ONE {
                let sv = core::slice::from_raw_parts_mut(s, mn);
                for x in sv {
                    *x /= sigma;
                }
            }
            true
        })
    }
}

/// Minimum LWORK of xGESDD, path by path as in LAPACK's dgesdd.f (checked against
/// OpenBLAS by `tests/vs_openblas.rs::minimum_workspaces_match_openblas`).
fn gesdd_minwrk(m: usize, n: usize, wntqn: bool, wntqo: bool, wntqs: bool) -> usize {
    let mn = m.min(n) as u128;
    if mn == 0 {
        return 1;
    }
    let mx = m.max(n) as u128;
    let mnthr = mn * 11 / 6;
    let bdspac = if wntqn { 7 * mn } else { 3 * mn * mn + 4 * mn };
    let w = if mx >= mnthr {
        if wntqn {
            bdspac + mn
        } else if wntqo {
            bdspac + 2 * mn * mn + 3 * mn
        } else if wntqs {
            bdspac + mn * mn + 3 * mn
        } else {
            mn * mn + (3 * mn + bdspac).max(mn + mx)
        }
    } else if wntqo {
        3 * mn + mx.max(mn * mn + bdspac)
    } else {
        3 * mn + mx.max(bdspac)
    };
    w.min(usize::MAX as u128) as usize
}

/// SVD `A = U * SIGMA * V^T` by faer (divide and conquer for large bidiagonals, like
/// LAPACK's xGESDD). `JOBZ = 'A' | 'S' | 'O' | 'N'` exactly as in LAPACK. Singular values
/// are nonnegative, in descending order. `IWORK` (8*min(M,N)) is not used.
/// The contents of `A` are destroyed only for `JOBZ = 'O'` (they are preserved otherwise).
/// `INFO = -4` if `A` contains NaN (as LAPACK 3.12), `INFO = 1` if faer did not converge.
#[allow(clippy::too_many_arguments)]
pub unsafe fn gesdd<T: Scalar>(
    name: &'static str,
    jobz: *const c_char,
    m: *const Int,
    n: *const Int,
    a: *mut T,
    lda: *const Int,
    s: *mut T,
    u: *mut T,
    ldu: *const Int,
    vt: *mut T,
    ldvt: *const Int,
    work: *mut T,
    lwork: *const Int,
    _iwork: *mut Int,
    info: *mut Int,
) {
    let r = outer(name, || unsafe {
        (|| -> Result<(), Int> {
            nonnull(info, true, 14)?;
            let jz = char_arg(jobz, 1)?;
            let wntqa = lsame(jz, b'A');
            let wntqs = lsame(jz, b'S');
            let wntqo = lsame(jz, b'O');
            let wntqn = lsame(jz, b'N');
            let lwork = arg(lwork, 12)?;
            let lquery = lwork == -1;
            if !(wntqa || wntqs || wntqo || wntqn) {
                return Err(1);
            }
            let m = arg(m, 2)?;
            if m < 0 {
                return Err(2);
            }
            let n = arg(n, 3)?;
            if n < 0 {
                return Err(3);
            }
            let lda = arg(lda, 5)?;
            if lda < max1(m) {
                return Err(5);
            }
            let ldu = arg(ldu, 8)?;
            if ldu < 1 || ((wntqa || wntqs || (wntqo && m < n)) && ldu < m) {
                return Err(8);
            }
            let ldvt = arg(ldvt, 10)?;
            if ldvt < 1 || ((wntqa || (wntqo && m >= n)) && ldvt < n) || (wntqs && ldvt < m.min(n)) {
                return Err(10);
            }
            let (mu, nu) = (m as usize, n as usize);
            let mn = mu.min(nu);
            let (uv, vv) = if wntqn {
                (Vecs::No, Vecs::No)
            } else if wntqs {
                (Vecs::Thin, Vecs::Thin)
            } else if wntqa {
                (Vecs::Full, Vecs::Full)
            } else if mu >= nu {
                (Vecs::Over, Vecs::Full)
            } else {
                (Vecs::Full, Vecs::Over)
            };
            let minwrk = gesdd_minwrk(mu, nu, wntqn, wntqo, wntqs);
            let lwkopt = if mn == 0 {
                minwrk
            } else {
                minwrk.max(req_elems::<T>(svd_scratch::<T>(mu, nu, uv, vv).0))
            };
            nonnull(work, true, 11)?;
            work.write(T::from_lwork(lwkopt));
            if (lwork as i64) < minwrk.min(i64::MAX as usize) as i64 && !lquery {
                return Err(12);
            }
            info.write(0);
            if lquery || mn == 0 {
                return Ok(());
            }
            nonnull(a, true, 4)?;
            nonnull(s, true, 6)?;
            nonnull(u, uv == Vecs::Thin || uv == Vecs::Full, 7)?;
            nonnull(vt, vv == Vecs::Thin || vv == Vecs::Full, 9)?;
            if max_abs(mat_ref(a as *const T, mu, nu, lda as usize)).is_nan() {
                info.write(-4);
                return Ok(());
            }
            let ok = guard(name, || {
                let conv = svd_core(
                    mu,
                    nu,
                    a,
                    lda as usize,
                    s,
                    u,
                    ldu as usize,
                    vt,
                    ldvt as usize,
                    work,
                    lwork as usize,
                    uv,
                    vv,
                );
                info.write(if conv { 0 } else { 1 });
            });
            if !ok {
                info.write(INTERNAL_ERROR);
            }
            work.write(T::from_lwork(lwkopt));
            Ok(())
        })()
    });
    report(name, info, r);
}

/// Minimum LWORK of xGESVD, as computed in LAPACK 3.12's dgesvd.f: `max(3*mn + mx, 5*mn)`,
/// except `max(4*mn, 5*mn)` when the long side's vectors are not wanted and
/// `mx >= 1.6*mn` (paths 1 and 1t).
fn gesvd_minwrk(m: usize, n: usize, long_side_none: bool) -> usize {
    let mn = m.min(n);
    if mn == 0 {
        return 1;
    }
    let mx = m.max(n);
    let mnthr = ((mn as f32) * 1.6f32) as usize;
    if mx >= mnthr && long_side_none {
        mn.saturating_mul(5)
    } else {
        mn.saturating_mul(3).saturating_add(mx).max(mn.saturating_mul(5))
    }
}

/// SVD by faer with LAPACK xGESVD's interface: `JOBU`, `JOBVT` in `'A' | 'S' | 'O' | 'N'`
/// (not both `'O'`). The contents of `A` are preserved unless one of them is `'O'`.
/// `INFO = 1` if faer did not converge (LAPACK: number of unconverged superdiagonals).
#[allow(clippy::too_many_arguments)]
pub unsafe fn gesvd<T: Scalar>(
    name: &'static str,
    jobu: *const c_char,
    jobvt: *const c_char,
    m: *const Int,
    n: *const Int,
    a: *mut T,
    lda: *const Int,
    s: *mut T,
    u: *mut T,
    ldu: *const Int,
    vt: *mut T,
    ldvt: *const Int,
    work: *mut T,
    lwork: *const Int,
    info: *mut Int,
) {
    let r = outer(name, || unsafe {
        (|| -> Result<(), Int> {
            nonnull(info, true, 14)?;
            let ju = char_arg(jobu, 1)?;
            let jv = char_arg(jobvt, 2)?;
            let mode = |c: u8| {
                if lsame(c, b'A') {
                    Some(Vecs::Full)
                } else if lsame(c, b'S') {
                    Some(Vecs::Thin)
                } else if lsame(c, b'O') {
                    Some(Vecs::Over)
                } else if lsame(c, b'N') {
                    Some(Vecs::No)
                } else {
                    None
                }
            };
            let lwork = arg(lwork, 13)?;
            let lquery = lwork == -1;
            let uv = mode(ju).ok_or(1)?;
            let vv = match mode(jv) {
                None => return Err(2),
                Some(Vecs::Over) if uv == Vecs::Over => return Err(2),
                Some(v) => v,
            };
            let m = arg(m, 3)?;
            if m < 0 {
                return Err(3);
            }
            let n = arg(n, 4)?;
            if n < 0 {
                return Err(4);
            }
            let lda = arg(lda, 6)?;
            if lda < max1(m) {
                return Err(6);
            }
            let ldu = arg(ldu, 9)?;
            if ldu < 1 || (matches!(uv, Vecs::Full | Vecs::Thin) && ldu < m) {
                return Err(9);
            }
            let ldvt = arg(ldvt, 11)?;
            if ldvt < 1 || (vv == Vecs::Full && ldvt < n) || (vv == Vecs::Thin && ldvt < m.min(n)) {
                return Err(11);
            }
            let (mu, nu) = (m as usize, n as usize);
            let mn = mu.min(nu);
            let long_side_none = if mu >= nu { uv == Vecs::No } else { vv == Vecs::No };
            let minwrk = gesvd_minwrk(mu, nu, long_side_none);
            let lwkopt = if mn == 0 {
                minwrk
            } else {
                minwrk.max(req_elems::<T>(svd_scratch::<T>(mu, nu, uv, vv).0))
            };
            nonnull(work, true, 12)?;
            work.write(T::from_lwork(lwkopt));
            if (lwork as i64) < minwrk.min(i64::MAX as usize) as i64 && !lquery {
                return Err(13);
            }
            info.write(0);
            if lquery || mn == 0 {
                return Ok(());
            }
            nonnull(a, true, 5)?;
            nonnull(s, true, 7)?;
            nonnull(u, matches!(uv, Vecs::Thin | Vecs::Full), 8)?;
            nonnull(vt, matches!(vv, Vecs::Thin | Vecs::Full), 10)?;
            let ok = guard(name, || {
                let conv = svd_core(
                    mu,
                    nu,
                    a,
                    lda as usize,
                    s,
                    u,
                    ldu as usize,
                    vt,
                    ldvt as usize,
                    work,
                    lwork as usize,
                    uv,
                    vv,
                );
                info.write(if conv { 0 } else { 1 });
            });
            if !ok {
                info.write(INTERNAL_ERROR);
            }
            work.write(T::from_lwork(lwkopt));
            Ok(())
        })()
    });
    report(name, info, r);
}

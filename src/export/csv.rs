//! CSV exporters: matrices with a header of state names, eigenvalue tables, trajectories.
//! Numbers use the shortest round-trip form ([`crate::format::shortest`]).

use crate::format::shortest;
use crate::sim::Trajectory;
use nalgebra::{Complex, DMatrix};

fn write(rows: impl IntoIterator<Item = Vec<String>>) -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        // Writing to a Vec cannot fail except on inconsistent row lengths, which we never produce.
        w.write_record(&r).expect("csv row");
    }
    String::from_utf8(w.into_inner().expect("csv flush")).expect("csv is UTF-8")
}

/// A matrix: one header row (`header`, usually the state names), then one row per matrix row.
pub fn matrix(header: &[String], m: &DMatrix<f64>) -> String {
    let head = std::iter::once(header.to_vec());
    let body = m.row_iter().map(|r| r.iter().map(|x| shortest(*x)).collect());
    write(head.chain(body))
}

/// Eigenvalues with columns re, im, abs, in the given order.
pub fn eigenvalues(eigs: &[Complex<f64>]) -> String {
    let head = std::iter::once(vec!["re".into(), "im".into(), "abs".into()]);
    let body = eigs
        .iter()
        .map(|z| vec![shortest(z.re), shortest(z.im), shortest(z.norm())]);
    write(head.chain(body))
}

/// Columns `k, t, <prefix…>, <states…>, <inputs…>`; t = k·Ts in seconds.
/// `prefix` holds leading columns repeated on every row (e.g. a controller label).
pub fn trajectory_rows<'a>(prefix: &[String], tr: &'a Trajectory) -> impl Iterator<Item = Vec<String>> + 'a {
    let prefix = prefix.to_vec();
    (0..tr.len()).map(move |k| {
        let mut row = prefix.clone();
        row.push(k.to_string());
        row.push(shortest(tr.time(k)));
        row.extend(tr.states.row(k).iter().map(|x| shortest(*x)));
        row.extend(tr.inputs.row(k).iter().map(|x| shortest(*x)));
        row
    })
}

/// Header for [`trajectory_rows`].
pub fn trajectory_header(prefix: &[&str], states: &[String], inputs: &[String]) -> Vec<String> {
    let mut h: Vec<String> = prefix.iter().map(|s| s.to_string()).collect();
    h.push("k".into());
    h.push("t".into());
    h.extend(states.iter().cloned());
    h.extend(inputs.iter().cloned());
    h
}

/// One trajectory: `k, t, states…, inputs…`.
pub fn trajectory(states: &[String], inputs: &[String], tr: &Trajectory) -> String {
    let head = std::iter::once(trajectory_header(&[], states, inputs));
    write(head.chain(trajectory_rows(&[], tr)))
}

/// Several labelled trajectories in long format: `controller, k, t, states…, inputs…`.
pub fn trajectories(states: &[String], inputs: &[String], labelled: &[(String, &Trajectory)]) -> String {
    let head = std::iter::once(trajectory_header(&["controller"], states, inputs));
    let body = labelled
        .iter()
        .flat_map(|(label, tr)| trajectory_rows(std::slice::from_ref(label), tr));
    write(head.chain(body))
}

/// A generic table from a header and rows of already-formatted cells.
pub fn table(header: &[&str], rows: &[Vec<String>]) -> String {
    let head = std::iter::once(header.iter().map(|s| s.to_string()).collect());
    write(head.chain(rows.iter().cloned()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matrix_has_header_and_round_trips() {
        let m = DMatrix::from_row_slice(2, 2, &[1.0 / 3.0, -2.0, 1e-20, 0.0]);
        let s = matrix(&["a".into(), "b,c".into()], &m);
        let mut r = ::csv::Reader::from_reader(s.as_bytes());
        assert_eq!(r.headers().unwrap().iter().collect::<Vec<_>>(), ["a", "b,c"]);
        let vals: Vec<Vec<f64>> = r
            .records()
            .map(|row| row.unwrap().iter().map(|x| x.parse().unwrap()).collect())
            .collect();
        assert_eq!(vals, vec![vec![1.0 / 3.0, -2.0], vec![1e-20, 0.0]]);
    }

    #[test]
    fn eigenvalue_table_has_modulus() {
        let s = eigenvalues(&[Complex::new(0.6, 0.8)]);
        assert_eq!(s, "re,im,abs\n0.6,0.8,1\n");
    }
}

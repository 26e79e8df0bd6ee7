fn main() {
    let t = std::time::Instant::now();
    for name in ["ambient-cube", "ad-linear", "ad-cos2", "ad-rbf", "ad-rgb"] {
        let b = probepack::basis::Basis::from_name(name).unwrap();
        let rows = probepack::table::table(&[b], &[2, 3, 4, 5]).unwrap();
        for r in rows {
            println!(
                "{} {} plain {:.7e} cum {:.7e} pub {:?}",
                r.basis, r.order, r.plain, r.cumulative, r.published
            );
        }
    }
    println!("{:?}", t.elapsed());
}

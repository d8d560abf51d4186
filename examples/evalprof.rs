use poecal::model::Model;
use poecal::observability::*;
use std::time::Instant;
fn main() {
    let model = Model::from_toml_file(std::path::Path::new("datasets/models/pa10.toml")).unwrap();
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(1);
    let home = poecal::sim::paper_home_pose();
    let qs: Vec<Vec<f64>> = (0..1000)
        .map(|_| poecal::sim::random_joints_near(&mut rng, &model, &home, 0.26))
        .collect();
    let ids: Vec<i64> = (0..1000).collect();
    let pool = InfoPool::new(&model, &ids, &qs, ColumnScaling::None).unwrap();
    let mut ws = Workspace::new(pool.m);
    let sets: Vec<Vec<usize>> = (0..2000)
        .map(|_| rand::seq::index::sample(&mut rng, 1000, 20).into_vec())
        .collect();
    let mut buf = pool.new_info();
    let t = Instant::now();
    for s in &sets {
        pool.sum_info(s, &mut buf);
    }
    println!("sum: {:.2} us", t.elapsed().as_secs_f64() / 2000.0 * 1e6);
    {
        let m = pool.m;
        let mut a = vec![0.0; packed_len(m)];
        let (mut d, mut e, mut v, mut w) = (vec![0.0; m], vec![0.0; m], vec![0.0; m], vec![0.0; m]);
        let t = Instant::now();
        for s in &sets {
            pool.sum_info(s, &mut a);
            tridiagonalize_packed(&mut a, m, &mut d, &mut e, &mut v, &mut w);
        }
        println!(
            "sum+tridiag: {:.2} us",
            t.elapsed().as_secs_f64() / 2000.0 * 1e6
        );
        let t = Instant::now();
        let mut acc = 0.0;
        for _ in 0..2000 {
            acc += laguerre_extreme(&d, &e, -1.0, 100.0);
        }
        println!(
            "laguerre one: {:.2} us {acc}",
            t.elapsed().as_secs_f64() / 2000.0 * 1e6
        );
    }
    for idx in Index::ALL {
        let t = Instant::now();
        let mut acc = 0.0;
        for s in &sets {
            pool.sum_info(s, &mut buf);
            acc += index_of_info(&buf, pool.m, 20, idx, &mut ws);
        }
        println!(
            "{idx}: {:.2} us total per eval ({acc})",
            t.elapsed().as_secs_f64() / 2000.0 * 1e6
        );
    }
}
#[allow(dead_code)]
fn x() {}

use mpcc::closed_loop::*;
use mpcc::path::*;
use mpcc::plant::*;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let vmax: f64 = args.get(1).map(|s| s.parse().unwrap()).unwrap_or(0.2);
    let qc: f64 = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(10.0);
    let qt: f64 = args.get(3).map(|s| s.parse().unwrap()).unwrap_or(10.0);
    let disc =
        if args.get(4).map(|s| s == "euler").unwrap_or(false) { Discretisation::Euler } else { Discretisation::Zoh };
    let w: Vec<[f64; 2]> = vec![
        [0.0, 0.0],
        [10.0, 0.0],
        [20.0, 0.0],
        [27.0, 0.0],
        [29.0, 0.2],
        [29.8, 1.0],
        [30.0, 3.0],
        [30.0, 10.0],
        [30.0, 16.0],
        [30.6, 18.8],
        [32.0, 20.0],
        [33.4, 18.8],
        [34.0, 16.0],
        [34.0, 6.0],
        [35.0, 2.0],
        [38.0, 0.0],
        [41.0, 2.0],
        [42.0, 6.0],
        [42.0, 18.0],
        [42.3, 19.7],
        [44.0, 20.0],
        [52.0, 20.0],
        [58.0, 24.0],
        [60.0, 30.0],
        [58.0, 36.0],
        [52.0, 40.0],
        [40.0, 40.0],
        [30.0, 40.0],
        [20.0, 40.0],
    ];
    let path = QuinticSpline::through(&w, SplineOptions::default()).unwrap();
    println!("length {}", path.length());
    let mut maxerr: f64 = 0.0;
    let n = 200000;
    for i in 0..=n {
        let th = path.theta_start() * (1.0 - i as f64 / n as f64);
        let p = path.point(th);
        maxerr = maxerr.max((p.d1.norm() - 1.0).abs());
    }
    println!("speed err {maxerr:e}");
    let g = mpcc::stability::g_assumption4(&PlantParams::table_ii(), &path, 16);
    println!("G {g}");
    let sim = SimulationSettings::nominal(disc);
    let s = ControllerSettings::paper(qc, qt, vmax);
    let t = std::time::Instant::now();
    let r = simulate(&path, &sim, &s).unwrap();
    println!("{:?} {:?}", r.status, r.summary);
    println!("p1 {:?}", r.procedure1.iterations.iter().map(|i| (i.du, i.dv)).collect::<Vec<_>>());
    println!("wall {:?}", t.elapsed());
}

use polscat::{parse_model, Geometry};
use std::time::Instant;
fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let samples: usize = a[0].parse().unwrap();
    let slopes = if a[1] == "smooth" {
        String::new()
    } else {
        format!(
            "slopes = {{ distribution = \"gaussian\", rms = {} }}\n",
            a[1]
        )
    };
    let extra = a.get(2).cloned().unwrap_or_default();
    let m = parse_model(&format!("[[component]]\ntype = \"radiative-transfer\"\nn = 1.5\n{slopes}phase = \"rayleigh-hg\"\ng = 0.3\nalbedo = 0.999\nsamples = {samples}\n{extra}\n"), "w.toml").unwrap();
    let g: Vec<Geometry> = (-89..=89)
        .map(|t: i32| {
            Geometry::from_degrees(60.0, (t as f64).abs(), if t < 0 { 180.0 } else { 0.0 }).unwrap()
        })
        .collect();
    let t0 = Instant::now();
    if let polscat::Component::RadiativeTransfer(rt) = &m.components()[0].component {
        let c0 = cpu();
        let paths = rt.trace_paths(60f64.to_radians());
        let c1 = cpu();
        let _e: Vec<_> = g.iter().map(|x| rt.estimate_with(&paths, x)).collect();
        let c2 = cpu();
        println!(
            "trace {:.3}s CPU, next events {:.3}s CPU, flights {:?}",
            c1 - c0,
            c2 - c1,
            paths.flights()
        );
    }
    let t0b = Instant::now();
    let _ = t0b;
    let e = m.estimate_many(&g);
    let wall = t0.elapsed().as_secs_f64();
    let mut w00 = 0f64;
    let mut w = 0f64;
    let mut a00 = 0f64;
    let mut ao = 0f64;
    for (t, x) in (-89i32..=89).zip(&e) {
        let m00 = x.value[(0, 0)];
        let r00 = x.stderr[(0, 0)] / m00;
        let mut ro = 0f64;
        let mut arg = (0, 0);
        for i in 0..4 {
            for j in 0..4 {
                if i + j > 0 {
                    let r = x.stderr[(i, j)] / m00;
                    if r > ro {
                        ro = r;
                        arg = (i, j);
                    }
                }
            }
        }
        w00 = w00.max(r00);
        w = w.max(ro);
        a00 += r00 * r00 / 179.0;
        ao += ro * ro / 179.0;
        if std::env::var("PROBE_V").is_ok() && (t % 10 == 0 || t.abs() > 85) {
            println!(
                "{t:4} m00 {m00:.5} se00 {:.4}% worst other {:.4}% at m{}{}  m10/m00 {:+.4}",
                r00 * 100.0,
                ro * 100.0,
                arg.0,
                arg.1,
                x.value[(1, 0)] / m00
            );
        }
    }
    println!("wall {wall:.2}s  max se00 {:.3}%  max other {:.3}%  rms se00 {:.3}% rms worst-other {:.3}%", w00*100.0, w*100.0, a00.sqrt()*100.0, ao.sqrt()*100.0);
}
#[allow(dead_code)]
pub fn cpu() -> f64 {
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut u) };
    let t = |v: libc::timeval| v.tv_sec as f64 + v.tv_usec as f64 * 1e-6;
    t(u.ru_utime) + t(u.ru_stime)
}

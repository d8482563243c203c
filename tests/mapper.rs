//! Frames mapped one at a time in memory (`eyetone::Mapper`) give the bytes
//! `map` writes for the same frames as files, under several option sets,
//! and its saved state carries the eye across a restart.

mod util;
use eyetone::{
    encode_codes, Adaptation, BitDepth, Chromaticities, Compression, Config, EffectMode, Frame, Mapper,
    MapperState,
};
use std::path::Path;
use util::*;

const W: usize = 160;
const H: usize = 90;
const FRAMES: usize = 30;

/// Frame `t` of a room whose light drops 300× at frame 12, with a lamp, in cd/m².
fn pixel(t: usize, x: usize, y: usize) -> (f32, f32, f32) {
    let k = if t < 12 { 1.0 } else { 1.0 / 300.0 };
    if (x as i32 - 40).pow(2) + (y as i32 - 30).pow(2) < 30 {
        (2e4 * k, 1.8e4 * k, 1.2e4 * k)
    } else {
        let v = (1.0 + ((x / 8 + y / 8 + t) % 5) as f32) * 30.0 * k;
        (v, 0.9 * v, 0.7 * v)
    }
}

fn frame(t: usize) -> Frame {
    let mut planes: [Vec<f32>; 3] = [vec![0.0; W * H], vec![0.0; W * H], vec![0.0; W * H]];
    for y in 0..H {
        for x in 0..W {
            let (r, g, b) = pixel(t, x, y);
            (planes[0][y * W + x], planes[1][y * W + x], planes[2][y * W + x]) = (r, g, b);
        }
    }
    Frame::from_rgb(None, "memory".into(), W, H, planes, &Chromaticities::REC709, 1.0)
}

/// `map`'s PNG bytes for the frames as files, with `flags`.
fn mapped(dir: &Path, flags: &[&str]) -> Vec<Vec<u8>> {
    for t in 0..FRAMES {
        write_exr(&dir.join(format!("in.{:04}.exr", t + 1)), W, H, |x, y| pixel(t, x, y));
    }
    let (input, out) = (dir.join("in.%04d.exr"), dir.join("out/f.%04d.png"));
    let mut args = vec!["map", input.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q"];
    args.extend_from_slice(flags);
    eyetone_ok(&args);
    pngs(&dir.join("out")).iter().map(|p| std::fs::read(p).unwrap()).collect()
}

fn pushed(m: &mut Mapper, frames: std::ops::Range<usize>) -> Vec<Vec<u8>> {
    frames.map(|t| encode_codes(&m.push(&frame(t)).unwrap().0, Compression::Fast).unwrap()).collect()
}

#[test]
fn pushed_frames_give_maps_bytes_and_the_state_carries_across() {
    let krawczyk = {
        let mut c = Config::default();
        c.adaptation.model = Adaptation::Krawczyk05;
        c.effects.glare = EffectMode::On;
        c
    };
    let ev = {
        let mut c = Config::default();
        c.adaptation.model = Adaptation::EvSpeed;
        c.fov_deg = 60.0;
        c
    };
    let sets: [(&[&str], Config, BitDepth); 3] = [
        (&[], Config::default(), BitDepth::Eight),
        (&["--adaptation", "krawczyk05", "--glare", "on"], krawczyk, BitDepth::Eight),
        (&["--adaptation", "ev-speed", "--fov", "60", "--bit-depth", "16"], ev, BitDepth::Sixteen),
    ];
    for (flags, config, depth) in sets {
        let d = tempfile::tempdir().unwrap();
        let want = mapped(d.path(), flags);
        assert_eq!(want.len(), FRAMES);
        let mut m = Mapper::new(config.clone(), 24.0, depth).unwrap();
        let got = pushed(&mut m, 0..FRAMES);
        for (t, (a, b)) in got.iter().zip(&want).enumerate() {
            assert!(a == b, "{flags:?}: frame {} differs from map's", t + 1);
        }
        // Ten frames, a state through JSON (another process), the rest.
        let mut first = Mapper::new(config, 24.0, depth).unwrap();
        let mut got = pushed(&mut first, 0..10);
        let json = serde_json::to_string(&first.state()).unwrap();
        let state: MapperState = serde_json::from_str(&json).unwrap();
        let mut second = Mapper::resume(state).unwrap();
        got.extend(pushed(&mut second, 10..FRAMES));
        assert!(got == want, "{flags:?}: a resumed mapper differs from map");
    }
}

#[test]
fn a_mapper_refuses_what_needs_the_frames_ahead_and_another_size() {
    let mut c = Config::default();
    c.adaptation.model = Adaptation::Shot;
    assert!(Mapper::new(c, 24.0, BitDepth::Eight).unwrap_err().to_string().contains("whole shot"));
    assert!(Mapper::new(Config::default(), 0.0, BitDepth::Eight).is_err());
    let mut m = Mapper::new(Config::default(), 24.0, BitDepth::Eight).unwrap();
    m.push(&frame(0)).unwrap();
    let small = Frame::from_rgb(
        None,
        "small".into(),
        8,
        8,
        [vec![1.0; 64], vec![1.0; 64], vec![1.0; 64]],
        &Chromaticities::REC709,
        1.0,
    );
    let e = m.push(&small).unwrap_err().to_string();
    assert!(e.contains("8 x 8") && e.contains("160 x 90"), "{e}");
}

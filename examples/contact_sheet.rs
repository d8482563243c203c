//! A contact sheet of a PNG sequence: `count` frames evenly spaced through
//! time, side by side, on one PNG. Prints the frame numbers it took.
//!
//! `cargo run --release --example contact_sheet -- 'out/f.%04d.png' 8 sheet.png`

use std::io::BufReader;

fn read_rgb(path: &std::path::Path) -> (usize, usize, Vec<u8>) {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut dec = png::Decoder::new(BufReader::new(file));
    dec.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut r = dec.read_info().unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let ch = info.color_type.samples();
    let rgb = buf[..info.buffer_size()]
        .chunks(ch)
        .flat_map(|p| if ch >= 3 { [p[0], p[1], p[2]] } else { [p[0]; 3] })
        .collect();
    (info.width as usize, info.height as usize, rgb)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 4 {
        eprintln!("usage: contact_sheet PATTERN COUNT OUT.png");
        std::process::exit(2);
    }
    let seq = eyetone::Sequence::discover_with(&args[1], &["png"]).unwrap_or_else(|e| panic!("{e}"));
    let count: usize = args[2].parse().expect("COUNT is a number");
    let n = seq.frames.len();
    let picks: Vec<usize> = (0..count.min(n)).map(|k| k * (n - 1) / (count.min(n) - 1).max(1)).collect();
    let images: Vec<_> = picks.iter().map(|&i| read_rgb(&seq.frames[i].path)).collect();
    let (w, h) = (images[0].0, images[0].1);
    let gap = 4;
    let sheet_w = images.len() * w + (images.len() - 1) * gap;
    let mut sheet = vec![255u8; sheet_w * h * 3];
    for (k, (iw, ih, rgb)) in images.iter().enumerate() {
        assert_eq!((*iw, *ih), (w, h), "frames differ in size");
        for y in 0..h {
            let dst = (y * sheet_w + k * (w + gap)) * 3;
            sheet[dst..dst + w * 3].copy_from_slice(&rgb[y * w * 3..(y + 1) * w * 3]);
        }
    }
    let out = std::fs::File::create(&args[3]).unwrap_or_else(|e| panic!("{}: {e}", args[3]));
    let mut enc = png::Encoder::new(std::io::BufWriter::new(out), sheet_w as u32, h as u32);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.write_header().unwrap().write_image_data(&sheet).unwrap();
    let numbers: Vec<String> =
        picks.iter().map(|&i| seq.frames[i].number.unwrap_or(i as i64).to_string()).collect();
    println!("{}", numbers.join(", "));
}

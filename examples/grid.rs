//! A grid of PNGs: `cols` a row, each box-filtered to `cell_w` pixels wide
//! (aspect kept; rows as tall as their tallest cell), with alpha composited
//! over mid grey. For the gallery (`scripts/gallery.sh`).
//!
//! `cargo run --release --example grid -- OUT.png CELL_W COLS a.png b.png …`

use std::io::BufReader;

/// A cell: its height and its pixels, `cell_w` wide.
type Cell = (usize, Vec<[f32; 3]>);

fn read(path: &str) -> (usize, usize, Vec<[f32; 3]>) {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let mut dec = png::Decoder::new(BufReader::new(file));
    dec.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut r = dec.read_info().unwrap_or_else(|e| panic!("{path}: {e}"));
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf).unwrap_or_else(|e| panic!("{path}: {e}"));
    let ch = info.color_type.samples();
    let px = buf[..info.buffer_size()]
        .chunks(ch)
        .map(|p| {
            let c = if ch >= 3 { [p[0], p[1], p[2]] } else { [p[0]; 3] };
            let a = if ch == 4 || ch == 2 { p[ch - 1] as f32 / 255.0 } else { 1.0 };
            c.map(|v| v as f32 * a + 128.0 * (1.0 - a))
        })
        .collect();
    (info.width as usize, info.height as usize, px)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 5 {
        eprintln!("usage: grid OUT.png CELL_W COLS IMAGE.png …");
        std::process::exit(2);
    }
    let (cell_w, cols): (usize, usize) = (args[2].parse().expect("CELL_W"), args[3].parse().expect("COLS"));
    let cells: Vec<Cell> = args[4..]
        .iter()
        .map(|p| {
            let (w, h, px) = read(p);
            let ch = (h * cell_w).div_ceil(w).max(1);
            let out = (0..ch * cell_w)
                .map(|i| {
                    let (x, y) = (i % cell_w, i / cell_w);
                    let (x0, x1) = (x * w / cell_w, ((x + 1) * w / cell_w).max(x * w / cell_w + 1).min(w));
                    let (y0, y1) = (y * h / ch, ((y + 1) * h / ch).max(y * h / ch + 1).min(h));
                    let mut s = [0.0f32; 3];
                    for yy in y0..y1 {
                        for xx in x0..x1 {
                            for (c, v) in s.iter_mut().zip(px[yy * w + xx]) {
                                *c += v;
                            }
                        }
                    }
                    s.map(|v| v / ((x1 - x0) * (y1 - y0)) as f32)
                })
                .collect();
            (ch, out)
        })
        .collect();
    let gap = 4;
    let width = cols * cell_w + (cols - 1) * gap;
    let rows: Vec<&[Cell]> = cells.chunks(cols).collect();
    let height: usize =
        rows.iter().map(|r| r.iter().map(|c| c.0).max().unwrap_or(0) + gap).sum::<usize>() - gap;
    let mut img = vec![255u8; width * height * 3];
    let mut top = 0;
    for row in rows {
        for (k, (ch, px)) in row.iter().enumerate() {
            for y in 0..*ch {
                for x in 0..cell_w {
                    let o = ((top + y) * width + k * (cell_w + gap) + x) * 3;
                    let p = px[y * cell_w + x];
                    img[o..o + 3].copy_from_slice(&p.map(|v| v.round().clamp(0.0, 255.0) as u8));
                }
            }
        }
        top += row.iter().map(|c| c.0).max().unwrap_or(0) + gap;
    }
    let out = std::fs::File::create(&args[1]).unwrap_or_else(|e| panic!("{}: {e}", args[1]));
    let mut enc = png::Encoder::new(std::io::BufWriter::new(out), width as u32, height as u32);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.write_header().unwrap().write_image_data(&img).unwrap();
}

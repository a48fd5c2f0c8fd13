//! The frame renderer's invariants on random seeds and actions, both variants: the view grid
//! of any size agrees with the fast 7x7 observation, a frame is its tiles (the cache gives
//! the drawn tile's bytes), the point-of-view frame has the carried object under the agent,
//! the PNG writer's file decodes to the frame, and the SVG is well formed. Pixel equality with
//! minigrid itself is `tests/python/test_frames.py`.

use proptest::prelude::*;

use rewardbias::envs::obs::{egocentric, OBS_LEN};
use rewardbias::envs::pixels::tile::{draw, TileKey};
use rewardbias::envs::pixels::{self, gen_obs_grid, FrameOpts};
use rewardbias::envs::{Action, Env, EnvKind, EnvSpec, Variant};

fn spec() -> impl Strategy<Value = EnvSpec> {
    let all: Vec<EnvSpec> = EnvKind::ALL
        .into_iter()
        .flat_map(|k| [Variant::Paper, Variant::Reference].map(|v| EnvSpec::new(k, v)))
        .collect();
    prop::sample::select(all)
}

fn walk(spec: EnvSpec, seed: u64, acts: &[u8]) -> Env {
    let mut e = Env::new(spec);
    e.reset(Some(seed));
    for &a in acts {
        let o = e.step(Action::ALL[a as usize]);
        if o.terminated || o.truncated {
            break;
        }
    }
    e
}

proptest! {
    #![proptest_config(crate::common::prop_config_with(64))]

    #[test]
    fn view_grid_matches_the_observation(spec in spec(), seed in 0u64..1000,
                                          acts in prop::collection::vec(0u8..7, 0..40)) {
        let e = walk(spec, seed, &acts);
        let see = spec.kind.see_through_walls();
        let v = gen_obs_grid(&e.state, see, 7);
        let mut obs = [0u8; OBS_LEN];
        egocentric(&e.state, see, &mut obs);
        for i in 0..7 {
            for j in 0..7 {
                let want = &obs[(i * 7 + j) * 3..(i * 7 + j) * 3 + 3];
                let got = if v.visible(i, j) { v.cell(i, j).encode() } else { [0, 0, 0] };
                prop_assert_eq!(&got[..], want, "view cell ({}, {})", i, j);
            }
        }
        // A larger view's centre column, nearest rows, is the 7x7 view's (where both see).
        let big = gen_obs_grid(&e.state, true, 9);
        let small = gen_obs_grid(&e.state, true, 7);
        for j in 0..7 {
            for i in 0..7 {
                prop_assert_eq!(big.cell(i + 1, j + 2), small.cell(i, j));
            }
        }
    }

    #[test]
    fn a_frame_is_its_tiles(spec in spec(), seed in 0u64..1000,
                            acts in prop::collection::vec(0u8..7, 0..30),
                            tile in 1usize..9, highlight: bool, pov: bool) {
        let e = walk(spec, seed, &acts);
        let see = spec.kind.see_through_walls();
        let o = FrameOpts { highlight, tile_size: tile, agent_pov: pov };
        let (frame, (h, w)) = pixels::frame(&e.state, see, o);
        prop_assert_eq!(frame.len(), h * w * 3);
        let n = if pov { 7 } else { e.state.grid.width };
        prop_assert_eq!((h, w), ((if pov { 7 } else { e.state.grid.height }) * tile, n * tile));
        // The agent's tile: on its cell facing its way, or at (3, 6) facing up in the view,
        // on what it carries there.
        let (cell, (ax, ay), dir) = if pov {
            (e.state.carrying, (3, 6), 3)
        } else {
            let (x, y) = (e.state.agent_pos.0 as usize, e.state.agent_pos.1 as usize);
            let c = e.state.grid.get(x, y);
            ((c.kind > 1).then_some(c), (x, y), e.state.agent_dir)
        };
        let lit = if pov { true } else {
            highlight // the agent always sees its own cell
        };
        let t = draw(TileKey { cell, agent_dir: Some(dir), highlight: lit, tile_size: tile });
        for r in 0..tile {
            let row = &frame[((ay * tile + r) * w + ax * tile) * 3..][..tile * 3];
            prop_assert_eq!(row, &t[r * tile * 3..(r + 1) * tile * 3], "agent tile row {}", r);
        }
    }
}

#[test]
fn png_decodes_to_the_frame() {
    use std::io::Read;
    let mut e = Env::new(EnvSpec::new(EnvKind::RedBlueDoors, Variant::Reference));
    e.reset(Some(4));
    let (rgb, (h, w)) = pixels::frame(&e.state, false, FrameOpts::default());
    let png = pixels::png::encode_rgb(&rgb, w, h);
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    // One IDAT after the 8-byte signature and the 25-byte IHDR chunk.
    let len = u32::from_be_bytes(png[33..37].try_into().unwrap()) as usize;
    assert_eq!(&png[37..41], b"IDAT");
    let mut raw = Vec::new();
    flate2::read::ZlibDecoder::new(&png[41..41 + len])
        .read_to_end(&mut raw)
        .unwrap();
    let rows: Vec<&[u8]> = raw.chunks(w * 3 + 1).collect();
    assert_eq!(rows.len(), h);
    for (y, r) in rows.iter().enumerate() {
        assert_eq!(r[0], 0, "filter byte");
        assert_eq!(&r[1..], &rgb[y * w * 3..(y + 1) * w * 3]);
    }
}

#[test]
fn svg_is_well_formed() {
    let mut e = Env::new(EnvSpec::new(EnvKind::DistShift1, Variant::Paper));
    e.reset(Some(0));
    let s = pixels::svg::layout(&e.state, 16, &[], &["a <b> & \"c\"".into()]);
    assert!(s.starts_with("<svg ") && s.trim_end().ends_with("</svg>"));
    assert!(s.contains("a &lt;b&gt; &amp; &quot;c&quot;"));
    // Every element opened is closed: all are self-closing but the root and the texts.
    let opened = s.matches('<').count();
    let closed = s.matches("/>").count() + 2 * s.matches("</text>").count() + 2;
    assert_eq!(opened, closed, "{s}");
}

//! RGB frames and the agent's view grid as numpy arrays, for the single and the vector env:
//! thin bindings over [`rewardbias::envs::pixels`], the frames written straight into arrays numpy
//! allocates.

use numpy::ndarray::ArrayView3;
use numpy::{PyArray2, PyArray3, PyArray4, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use rayon::prelude::*;

use rewardbias::envs::pixels::{self, FrameOpts, MAX_TILE_SIZE};
use rewardbias::envs::Env;

/// The options of `get_frame`, checked: a tile size outside 1..=256 is a `ValueError`.
pub(super) fn opts(highlight: bool, tile_size: i64, agent_pov: bool) -> PyResult<FrameOpts> {
    let o = FrameOpts {
        highlight,
        tile_size: usize::try_from(tile_size)
            .unwrap_or(0)
            .min(MAX_TILE_SIZE + 1),
        agent_pov,
    };
    o.check().map_err(|_| {
        PyValueError::new_err(format!(
            "tile_size {tile_size} is out of range: use 1 <= tile_size <= {MAX_TILE_SIZE} \
             (the reference's default is {})",
            pixels::TILE_PIXELS
        ))
    })?;
    Ok(o)
}

/// One env's frame, `(height, width, 3)` uint8.
pub(super) fn frame<'py>(py: Python<'py>, env: &Env, o: FrameOpts) -> Bound<'py, PyArray3<u8>> {
    let (h, w) = pixels::frame_shape(env.spec.grid_size(), o);
    // SAFETY: numpy allocates the array (any byte is a valid `u8`); it is written in full
    // below before Python sees it.
    let a = unsafe { PyArray3::<u8>::new(py, [h, w, 3], false) };
    {
        let mut rw = a.readwrite();
        let out = rw.as_slice_mut().expect("a new C-contiguous array");
        pixels::get_frame(&env.state, env.spec.kind.see_through_walls(), o, out);
    }
    a
}

/// Every env's frame, `(n, height, width, 3)` uint8, on `pool`'s threads if given (each
/// frame depends only on its env, so the bytes do not depend on the threads).
pub(super) fn frames<'py>(
    py: Python<'py>,
    envs: &[Env],
    o: FrameOpts,
    pool: Option<&rayon::ThreadPool>,
) -> Bound<'py, PyArray4<u8>> {
    let spec = envs[0].spec;
    let (h, w) = pixels::frame_shape(spec.grid_size(), o);
    let len = h * w * 3;
    // SAFETY: as in `frame`; every env's slice is written below.
    let a = unsafe { PyArray4::<u8>::new(py, [envs.len(), h, w, 3], false) };
    {
        let mut rw = a.readwrite();
        let out = rw.as_slice_mut().expect("a new C-contiguous array");
        let see = spec.kind.see_through_walls();
        // The env is not `Sync` (its observation cache); its state is.
        let states: Vec<&rewardbias::envs::EnvState> = envs.iter().map(|e| &e.state).collect();
        let draw =
            |(s, buf): (&&rewardbias::envs::EnvState, &mut [u8])| pixels::get_frame(s, see, o, buf);
        py.detach(|| match pool {
            None => states.iter().zip(out.chunks_mut(len)).for_each(draw),
            Some(p) => p.install(|| {
                states
                    .par_iter()
                    .zip(out.par_chunks_mut(len))
                    .with_min_len(states.len().div_ceil(p.current_num_threads()))
                    .for_each(draw)
            }),
        });
    }
    a
}

/// `gen_obs_grid(n)`: the view grid's encoding `(n, n, 3)` indexed `[i][j]` (invisible cells
/// empty, the agent's cell what it carries) and the visibility mask `(n, n)` `[i][j]`.
pub(super) fn obs_grid<'py>(
    py: Python<'py>,
    env: &Env,
    n: i64,
) -> PyResult<(Bound<'py, PyArray3<u8>>, Bound<'py, PyArray2<bool>>)> {
    const LIMIT: i64 = 255;
    if n < 3 || n % 2 == 0 || n > LIMIT {
        return Err(PyValueError::new_err(format!(
            "agent_view_size {n} is not supported: use an odd size, 3 <= size <= {LIMIT}"
        )));
    }
    let n = n as usize;
    let v = pixels::gen_obs_grid(&env.state, env.spec.kind.see_through_walls(), n);
    let mut enc = vec![0u8; n * n * 3];
    let mut mask = vec![false; n * n];
    for i in 0..n {
        for j in 0..n {
            let k = i * n + j;
            enc[k * 3..k * 3 + 3].copy_from_slice(&v.cell(i, j).encode());
            mask[k] = v.visible(i, j);
        }
    }
    let view = ArrayView3::from_shape((n, n, 3), &enc[..]).expect("n x n x 3 bytes");
    let mask = numpy::ndarray::Array2::from_shape_vec((n, n), mask).expect("n x n");
    Ok((
        PyArray3::from_array(py, &view),
        PyArray2::from_owned_array(py, mask),
    ))
}

/// `Grid.render_tile(obj, agent_dir, highlight, tile_size)` for the encoding `(type, color,
/// state)` (type 0 or 1 for no object): `(tile_size, tile_size, 3)` uint8, what a frame
/// copies. For the tests, which compare every tile with minigrid's.
#[pyfunction]
#[pyo3(signature = (code, agent_dir = None, highlight = false, tile_size = 32))]
pub(super) fn _render_tile<'py>(
    py: Python<'py>,
    code: (u8, u8, u8),
    agent_dir: Option<u8>,
    highlight: bool,
    tile_size: i64,
) -> PyResult<Bound<'py, PyArray3<u8>>> {
    let o = opts(highlight, tile_size, false)?;
    let cell = rewardbias::envs::grid::Cell::decode([code.0, code.1, code.2])
        .filter(|c| c.kind != rewardbias::envs::grid::obj::AGENT)
        .ok_or_else(|| PyValueError::new_err(format!("{code:?} is not an object encoding")))?;
    if agent_dir.is_some_and(|d| d > 3) {
        return Err(PyValueError::new_err("agent_dir must be 0..=3 or None"));
    }
    let key = pixels::tile::TileKey {
        cell: (cell.kind > rewardbias::envs::grid::obj::EMPTY).then_some(cell),
        agent_dir,
        highlight,
        tile_size: o.tile_size,
    };
    let t = pixels::tile::draw(key);
    let view = ArrayView3::from_shape((o.tile_size, o.tile_size, 3), &t[..]).expect("a tile");
    Ok(PyArray3::from_array(py, &view))
}

"""The ``egad-like`` procedural object family: EGAD!-style CPPN shapes on a difficulty grid.

EGAD! (Morrison et al., RA-L 2020) evolves CPPNs with NEAT and MAP-Elites to fill a grid of
shape complexity × grasp difficulty. This module reconstructs the idea without NEAT:

* a *genome* is a small feed-forward network (JSON-able lists in ``params["nodes"]``) over
  EGAD!'s eight inputs, queried on EGAD!'s 25³ voxel grid and meshed with EGAD!'s pipeline
  (``generate``);
* the 7×7 *evaluation grid* ``A0``…``G6`` (letter = difficulty, A easiest; digit =
  complexity, 0 simplest) is filled MAP-Elites style from a seeded pool of random genomes
  plus a bounded mutation search (``evaluation_grid``);
* a *training set* of N objects is named on EGAD!'s 25×25 grid (``K13_2``: letter A..Y for
  difficulty, two-digit complexity 00..24, then the object's index in the set).

Complexity is EGAD!'s own measure; difficulty is a cheap reconstruction of EGAD!'s
(``graspdata.objects.complexity``). Both grids bin with the same *fixed* edges (see
``complexity_bin`` and ``difficulty_bin``), so a name means the same measured range in the
evaluation grid, in a training set of any size, and for any seed.
"""

from __future__ import annotations

import copy
import functools
import json
import math
import re
import string
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np
import trimesh
from scipy import ndimage
from skimage import measure
from trimesh.voxel.ops import fill_orthographic

from graspdata.objects.complexity import grasp_difficulty, shape_complexity
from graspdata.objects.sources import ObjectSource

SOURCE_NAME = "egad-like"
GENERATOR_VERSION = 1

GRID_RESOLUTION = 25  # EGAD!'s CPPN grid; the same genome is re-queried coarser if needed
MAX_FACES = 4000  # keeps convex decomposition and collision meshes cheap
TARGET_EXTENT_M = 0.10  # largest axis-aligned extent, as EGAD!
MIN_VOXELS = 125  # EGAD! drops meshes under (0.02 m)³ at 0.004 m per voxel: 5³ voxels
MAX_OCCUPANCY = 0.9  # above this the grid is (nearly) full: the shape is the grid's cube
MAX_SHELL_OCCUPANCY = 0.4  # above this the grid's walls, not the genome, shape a box
MIN_THICKNESS_VOXELS = 5  # thinner bodies are voxel staircases, complex only by aliasing
HUMPHREY_ALPHA = 0.1
HUMPHREY_BETA = 0.25  # EGAD!'s smooth_mesh
HUMPHREY_ITERATIONS = 10

INPUT_NAMES = ("x", "y", "z", "r_xy", "r_xz", "r_yz", "r_xyz", "bias")
CELL_LETTERS = string.ascii_uppercase
EVAL_BINS = 7
TRAIN_BINS = 25

# Fixed bin ranges; values outside are clipped into the first or last bin. EGAD!'s rule,
# int(clip(H - 1, 0, 4 - eps) / 4 * bins), uses H in [1, 5] bits and q75 in [0.0005, 0.004]
# for its own generator and Dex-Net metric. Ours are fitted, once and by hand, to what this
# generator and ``grasp_difficulty`` span (seeded pools: H about 1.4 to 5.5 bits, with a
# smooth 25³ blob near 1.5; difficulty about 0.15 to 1.0, mostly above 0.3), so that each
# of the 7 bins per axis gets candidates. A reconstruction, not EGAD!'s numbers.
COMPLEXITY_RANGE_BITS = (1.5, 4.5)
DIFFICULTY_RANGE = (0.3, 1.0)

_ACTIVATIONS: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "sin": np.sin,
    "gauss": lambda z: np.exp(-(z * z)),
    "sigmoid": lambda z: 0.5 * (1.0 + np.tanh(0.5 * z)),  # overflow-free logistic
    "tanh": np.tanh,
    "abs": np.abs,
    "identity": lambda z: z,
}


class DegenerateGenomeError(ValueError):
    """The genome's shape is empty, fills the grid, or does not mesh into one clean body."""


# --------------------------------------------------------------------------- CPPN genome


@dataclass(frozen=True)
class Node:
    """One CPPN node: ``activation(bias + Σ weight · value[source])``.

    Sources index the inputs (0..7, ``INPUT_NAMES``) and then earlier nodes (8 + k for the
    k-th node), so every genome is feed-forward by construction. The last node is the output.
    """

    activation: str
    bias: float
    inputs: tuple[tuple[int, float], ...]

    def to_json(self) -> dict[str, Any]:
        return {
            "activation": self.activation,
            "bias": self.bias,
            "inputs": [[source, weight] for source, weight in self.inputs],
        }


def parse_nodes(params: Mapping[str, Any]) -> list[Node]:
    """The genome's nodes from ``params``, checked: a ValueError says what is wrong."""
    version = params.get("version")
    if version != GENERATOR_VERSION:
        raise ValueError(f"egad-like params are version {version!r}, need {GENERATOR_VERSION}")
    raw_nodes = params.get("nodes")
    if not isinstance(raw_nodes, Sequence) or not raw_nodes:
        raise ValueError("egad-like params need a non-empty 'nodes' list")
    return [_parse_node(index, raw) for index, raw in enumerate(raw_nodes)]


def _parse_node(index: int, raw: Any) -> Node:
    try:
        activation = raw["activation"]
        bias = float(raw["bias"])
        inputs = tuple((int(source), float(weight)) for source, weight in raw["inputs"])
    except (KeyError, TypeError, ValueError) as error:
        raise ValueError(f"node {index} is malformed ({error!r}): {raw!r}") from error
    if activation not in _ACTIVATIONS:
        raise ValueError(f"node {index}: unknown activation {activation!r}")
    for source, _ in inputs:
        if not 0 <= source < len(INPUT_NAMES) + index:
            raise ValueError(f"node {index}: source {source} is not an input or earlier node")
    return Node(activation, bias, inputs)


@functools.lru_cache(maxsize=8)
def _input_grid(resolution: int) -> tuple[np.ndarray, ...]:
    """EGAD!'s inputs on a resolution³ grid: voxel-centre coordinates scaled to [-1, 1],
    their radii, and a bias input of 1 (EGAD!'s code feeds 0 there, leaving the work to
    node biases; 1 makes the input mean something)."""
    axis = np.linspace(-1.0, 1.0, resolution)
    x, y, z = np.meshgrid(axis, axis, axis, indexing="ij")
    grid = (
        x,
        y,
        z,
        np.sqrt(x * x + y * y),
        np.sqrt(x * x + z * z),
        np.sqrt(y * y + z * z),
        np.sqrt(x * x + y * y + z * z),
        np.ones_like(x),
    )
    for array in grid:
        array.setflags(write=False)
    return grid


def _node_values(nodes: Sequence[Node], resolution: int) -> list[np.ndarray]:
    """Every input's and node's value on a resolution³ grid, in source-index order."""
    values = list(_input_grid(resolution))
    for node in nodes:
        total = np.full(values[0].shape, node.bias)
        for source, weight in node.inputs:
            total += weight * values[source]
        values.append(_ACTIVATIONS[node.activation](total))
    return values


def evaluate_cppn(nodes: Sequence[Node], resolution: int = GRID_RESOLUTION) -> np.ndarray:
    """The output node's value at every voxel centre of a resolution³ grid."""
    return _node_values(nodes, resolution)[-1]


# --------------------------------------------------------------------------- voxels → mesh


def _occupancy(nodes: Sequence[Node], resolution: int) -> np.ndarray:
    """Thresholded CPPN output (EGAD!: > 0.5); empty and full grids are rejected here."""
    occupied = evaluate_cppn(nodes, resolution) > 0.5
    if resolution == GRID_RESOLUTION:
        fraction = float(occupied.mean())
        if occupied.sum() < MIN_VOXELS or fraction > MAX_OCCUPANCY:
            raise DegenerateGenomeError(f"grid occupancy {fraction:.3f} is empty or full")
    return occupied


def _largest_component(solid: np.ndarray) -> np.ndarray:
    labels, count = ndimage.label(solid)
    if count == 0:
        raise DegenerateGenomeError("nothing is left after the binary opening")
    sizes = np.bincount(labels.ravel())[1:]
    return labels == 1 + int(np.argmax(sizes))


def _check_body_shape(solid: np.ndarray) -> None:
    """Reject bodies too small, too thin, or boxed in by the grid (resolution-relative)."""
    resolution = solid.shape[0]
    if solid.sum() < MIN_VOXELS * (resolution / GRID_RESOLUTION) ** 3:
        raise DegenerateGenomeError("the largest component is too small")
    occupied = np.argwhere(solid)
    thickness = int((occupied.max(axis=0) - occupied.min(axis=0)).min()) + 1
    if thickness < MIN_THICKNESS_VOXELS * resolution / GRID_RESOLUTION:
        raise DegenerateGenomeError(f"the body is only {thickness} voxels thick")
    interior = np.zeros_like(solid)
    interior[1:-1, 1:-1, 1:-1] = True
    shell_occupancy = float(solid[~interior].mean())
    if shell_occupancy > MAX_SHELL_OCCUPANCY:
        raise DegenerateGenomeError(f"the grid walls cut {shell_occupancy:.0%} of the body")


def _clean_voxels(occupied: np.ndarray) -> np.ndarray:
    """EGAD!'s clean-up (orthographic fill, binary opening), then one checked solid body.

    Keeping the largest 6-connected component and filling its cavities here, before
    meshing, makes the marching-cubes surface a single closed shell.
    """
    solid = _largest_component(ndimage.binary_opening(fill_orthographic(occupied)))
    _check_body_shape(solid)
    return ndimage.binary_fill_holes(solid)


def _voxels_to_mesh(solid: np.ndarray) -> trimesh.Trimesh:
    """Marching cubes (skimage, Lewiner) at the 0.5 level, outward normals, voxel units."""
    padded = np.pad(solid, 1).astype(np.float32)
    vertices, faces, _, _ = measure.marching_cubes(padded, level=0.5, method="lewiner")
    mesh = trimesh.Trimesh(vertices.astype(np.float64), faces)
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def _mesh_at(nodes: Sequence[Node], resolution: int) -> trimesh.Trimesh:
    return _voxels_to_mesh(_clean_voxels(_occupancy(nodes, resolution)))


def _mesh_within_face_budget(nodes: Sequence[Node]) -> trimesh.Trimesh:
    """The marching-cubes mesh on the 25³ grid, or on the finest coarser grid that keeps it
    within ``MAX_FACES`` (the CPPN is continuous, so it is the same shape, less finely
    sampled). Face count goes with the square of the resolution, which sets the first guess.
    Decimating instead would distort the angular deficits that complexity is measured on.
    """
    resolution = GRID_RESOLUTION
    mesh = _mesh_at(nodes, resolution)
    while len(mesh.faces) > MAX_FACES:
        guess = int(resolution * math.sqrt(MAX_FACES / len(mesh.faces)))
        resolution = min(resolution - 1, guess)
        if resolution < 8:
            raise DegenerateGenomeError("the surface is too large even on an 8³ grid")
        mesh = _mesh_at(nodes, resolution)
    return mesh


def _smooth_and_scale(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Humphrey smoothing (EGAD!'s β), AABB centred on the origin, largest extent 0.10 m."""
    trimesh.smoothing.filter_humphrey(
        mesh, alpha=HUMPHREY_ALPHA, beta=HUMPHREY_BETA, iterations=HUMPHREY_ITERATIONS
    )
    mesh.apply_translation(-mesh.bounds.mean(axis=0))
    mesh.apply_scale(TARGET_EXTENT_M / float(mesh.extents.max()))
    return mesh


def _check_solid(mesh: trimesh.Trimesh) -> None:
    if not (mesh.is_watertight and mesh.is_winding_consistent):
        raise DegenerateGenomeError("the mesh is not a closed, consistently wound surface")
    if mesh.body_count != 1:
        raise DegenerateGenomeError(f"the mesh has {mesh.body_count} bodies")
    if not mesh.volume > 0:
        raise DegenerateGenomeError("the mesh has no positive volume")


def generate(params: Mapping[str, Any]) -> trimesh.Trimesh:
    """The mesh of an egad-like genome, in metres: deterministic from ``params`` alone.

    EGAD!'s pipeline: CPPN on a 25³ grid (coarser only if the surface would exceed
    4000 faces), threshold 0.5, orthographic fill, binary opening, largest component,
    marching cubes, Humphrey smoothing, largest AABB extent 0.10 m (centred on the origin).
    The result is watertight, one body, outward-facing, with positive volume. Raises
    ``DegenerateGenomeError`` (a ValueError) for genomes that give no such shape, or a body
    under 125 voxels, under 5 voxels thick, or boxed in by the grid walls; the enumerators
    discard those, so every enumerated source generates.
    """
    mesh = _smooth_and_scale(_mesh_within_face_budget(parse_nodes(params)))
    _check_solid(mesh)
    return mesh


# --------------------------------------------------------------------------- genome sampling

# Structure of a sampled genome (indices into the value list of ``evaluate_cppn``):
# three "slab" nodes |n·(x, y, z) + b| give flat faces and polyhedra, optional detail nodes
# add bumps and lobes, and the sigmoid output mixes a base body (a Dirichlet blend of the
# radii r_xyz, r_xy, r_xz, r_yz and the slabs: balls, cylinders, plates, diamonds) with
# the detail. ``level`` in [0, 1] sets how many detail nodes there are, how high their
# frequencies and how strong their effect: it is the knob that spans simple → complex.
_SLAB_NODES = 3
_MAX_DETAIL_NODES = 8
_DETAIL_ACTIVATIONS = ("sin", "sin", "gauss", "gauss", "tanh", "abs", "sigmoid")
_BASE_SOURCES = (6, 3, 4, 5)  # r_xyz, r_xy, r_xz, r_yz
_FIRST_NODE = len(INPUT_NAMES)
_RADIUS_RANGE = (0.3, 0.9)  # of the base body, in grid units ([-1, 1] per axis)
_BLEND_CONCENTRATION = 0.3  # Dirichlet α: low values let one base term dominate
_FREQUENCY_GAIN = 10.0  # detail-node input weights have spread 1 + gain · level
_DETAIL_AMPLITUDE = (0.1, 3.0)  # output weight spread of detail nodes: a + b · level


def _rounded(value: float) -> float:
    """Weights and biases are stored to 6 decimals, which keeps the params JSON short."""
    return round(float(value), 6)


def _slab_node(rng: np.random.Generator) -> Node:
    normal = rng.normal(size=3)
    normal /= np.linalg.norm(normal)
    inputs = tuple((axis, _rounded(normal[axis])) for axis in range(3))
    return Node("abs", _rounded(rng.normal(0.0, 0.2)), inputs)


def _detail_node(rng: np.random.Generator, level: float, index: int) -> Node:
    """A hidden node reading 1-3 coordinates/radii or earlier detail nodes."""
    earlier = [_FIRST_NODE + _SLAB_NODES + k for k in range(index)]
    choices = list(range(7)) + earlier
    count = min(int(rng.integers(1, 4)), len(choices))
    frequency = 1.0 + _FREQUENCY_GAIN * level
    inputs = []
    for source in sorted(int(s) for s in rng.choice(choices, size=count, replace=False)):
        spread = frequency if source < 7 else 1.5
        inputs.append((source, _rounded(rng.normal(0.0, spread))))
    activation = str(rng.choice(_DETAIL_ACTIVATIONS))
    return Node(activation, _rounded(rng.normal(0.0, 1.0)), tuple(inputs))


def _output_node(rng: np.random.Generator, level: float, detail_count: int) -> Node:
    """Sigmoid of: radius·gain - gain·(blend of base radii and slabs) + detail terms."""
    gain = rng.uniform(3.0, 7.0)
    radius = rng.uniform(*_RADIUS_RANGE)
    sources = list(_BASE_SOURCES) + [_FIRST_NODE + k for k in range(_SLAB_NODES)]
    blend = rng.dirichlet([_BLEND_CONCENTRATION] * len(sources))
    inputs = [(source, -gain * share) for source, share in zip(sources, blend, strict=True)]
    inputs += [(axis, rng.normal(0.0, 1.0)) for axis in range(3) if rng.random() < 0.3]
    amplitude = _DETAIL_AMPLITUDE[0] + _DETAIL_AMPLITUDE[1] * level
    first_detail = _FIRST_NODE + _SLAB_NODES
    inputs += [(first_detail + k, rng.normal(0.0, amplitude)) for k in range(detail_count)]
    rounded = tuple((source, _rounded(weight)) for source, weight in inputs)
    return Node("sigmoid", _rounded(gain * radius), rounded)


def _centre_details(nodes: list[Node]) -> list[Node]:
    """Shift the output bias so every detail term has zero mean over the grid.

    Gauss, sigmoid and abs nodes are never negative, so an uncentred detail term would
    inflate the base body into the grid walls instead of carving it.
    """
    values = _node_values(nodes, GRID_RESOLUTION)
    output = nodes[-1]
    first_detail = _FIRST_NODE + _SLAB_NODES
    offset = sum(
        weight * float(values[source].mean())
        for source, weight in output.inputs
        if source >= first_detail
    )
    return nodes[:-1] + [Node(output.activation, _rounded(output.bias - offset), output.inputs)]


def sample_genome(rng: np.random.Generator, level: float) -> list[Node]:
    """A random genome; ``level`` in [0, 1] runs from plain bodies to busy, bumpy ones."""
    slabs = [_slab_node(rng) for _ in range(_SLAB_NODES)]
    jittered_count = round(level * _MAX_DETAIL_NODES + rng.uniform(-0.5, 0.5))
    detail_count = int(np.clip(jittered_count, 0, _MAX_DETAIL_NODES))
    details = [_detail_node(rng, level, k) for k in range(detail_count)]
    return _centre_details(slabs + details + [_output_node(rng, level, detail_count)])


def _jittered(nodes: Sequence[Node], rng: np.random.Generator) -> list[Node]:
    """Every weight and bias moved by ~30 % of itself (plus 0.1): a small step in shape."""

    def jitter(value: float) -> float:
        return _rounded(value + rng.normal(0.0, 0.3 * abs(value) + 0.1))

    return [
        Node(node.activation, jitter(node.bias), tuple((s, jitter(w)) for s, w in node.inputs))
        for node in nodes
    ]


def _with_detail_gain(nodes: list[Node], gain: float) -> list[Node]:
    """Output weights from detail nodes scaled by ``gain``: > 1 busier, < 1 plainer."""
    first_detail = _FIRST_NODE + _SLAB_NODES
    output = nodes[-1]
    inputs = tuple(
        (source, _rounded(weight * gain) if source >= first_detail else weight)
        for source, weight in output.inputs
    )
    return nodes[:-1] + [Node(output.activation, output.bias, inputs)]


def _with_extra_detail(nodes: list[Node], rng: np.random.Generator) -> list[Node]:
    """One more detail node, read by the output (hidden nodes keep their indices)."""
    detail_count = len(nodes) - 1 - _SLAB_NODES
    if detail_count >= _MAX_DETAIL_NODES:
        return nodes
    new_node = _detail_node(rng, level=0.7, index=detail_count)
    new_index = _FIRST_NODE + len(nodes) - 1
    output = nodes[-1]
    weight = _rounded(rng.normal(0.0, _DETAIL_AMPLITUDE[0] + _DETAIL_AMPLITUDE[1] * 0.7))
    output = Node(output.activation, output.bias, output.inputs + ((new_index, weight),))
    return nodes[:-1] + [new_node, output]


def mutate_genome(
    nodes: Sequence[Node], rng: np.random.Generator, complexity_step: int = 0
) -> list[Node]:
    """MAP-Elites' variation: a jittered copy, pushed toward more (``complexity_step`` > 0:
    stronger or extra detail nodes) or less (< 0: damped detail) complexity."""
    child = _jittered(nodes, rng)
    if complexity_step > 0:
        if rng.random() < 0.5:
            return _with_extra_detail(child, rng)
        return _with_detail_gain(child, float(rng.uniform(1.2, 2.0)))
    if complexity_step < 0:
        return _with_detail_gain(child, float(rng.uniform(0.3, 0.8)))
    return child


def genome_params(nodes: Sequence[Node]) -> dict[str, Any]:
    """The JSON-able params ``generate`` reads: the version and the node list."""
    return {"version": GENERATOR_VERSION, "nodes": [node.to_json() for node in nodes]}


# --------------------------------------------------------------------------- measurement


@dataclass(frozen=True)
class Candidate:
    """A genome whose mesh was built and measured (complexity in bits, difficulty in [0, 1])."""

    params: Mapping[str, Any]
    complexity_bits: float
    difficulty: float

    @functools.cached_property
    def key(self) -> str:
        """Identity of the genome, to never hand out the same one twice."""
        return json.dumps(self.params["nodes"], sort_keys=True)


def measure_genome(nodes: Sequence[Node]) -> Candidate | None:
    """Build and measure a genome; None if it is degenerate (never reaches the output)."""
    params = genome_params(nodes)
    try:
        mesh = generate(params)
    except DegenerateGenomeError:
        return None
    return Candidate(params, shape_complexity(mesh), grasp_difficulty(mesh, seed=0))


# --------------------------------------------------------------------------- binning


def _fixed_bin(value: float, value_range: tuple[float, float], bins: int) -> int:
    low, high = value_range
    fraction = (min(max(value, low), high) - low) / (high - low)
    return min(int(fraction * bins), bins - 1)


def complexity_bin(complexity_bits: float, bins: int) -> int:
    """Fixed complexity bins, EGAD!-style: ``bins`` equal slices of [1.5, 4.5] bits, clipped."""
    return _fixed_bin(complexity_bits, COMPLEXITY_RANGE_BITS, bins)


def difficulty_bin(difficulty: float, bins: int) -> int:
    """Fixed difficulty bins: ``bins`` equal slices of [0.3, 1.0], clipped (A = easiest)."""
    return _fixed_bin(difficulty, DIFFICULTY_RANGE, bins)


def _normalised(candidate: Candidate, bins: int) -> tuple[float, float]:
    """A candidate's (difficulty, complexity) in bin units: cell (i, j) spans [i, i+1)×[j, j+1)."""
    d_low, d_high = DIFFICULTY_RANGE
    c_low, c_high = COMPLEXITY_RANGE_BITS
    return (
        (candidate.difficulty - d_low) / (d_high - d_low) * bins,
        (candidate.complexity_bits - c_low) / (c_high - c_low) * bins,
    )


def _distance_to_centre(candidate: Candidate, cell: tuple[int, int], bins: int) -> float:
    difficulty, complexity = _normalised(candidate, bins)
    return math.hypot(difficulty - (cell[0] + 0.5), complexity - (cell[1] + 0.5))


def _cell_of(candidate: Candidate, bins: int) -> tuple[int, int]:
    return (
        difficulty_bin(candidate.difficulty, bins),
        complexity_bin(candidate.complexity_bits, bins),
    )


# --------------------------------------------------------------------------- evaluation grid

EVAL_POOL_SIZE = 480
EXTRA_SEARCH_ROUNDS = 8
PARENTS_PER_EMPTY_CELL = 3
_EVAL_POOL_STREAM = 0
_EVAL_MUTATION_STREAM = 1
_TRAIN_STREAM = 2
_TRAIN_MAX_ATTEMPTS = 100
_EVAL_CELL = re.compile(r"^[A-G][0-6]$")


def eval_cell_names() -> list[str]:
    """``A0``, ``A1`` … ``G6``: letter = difficulty bin (A easiest), digit = complexity bin."""
    return [f"{CELL_LETTERS[d]}{c}" for d in range(EVAL_BINS) for c in range(EVAL_BINS)]


def _cell_index(name: str) -> tuple[int, int]:
    return CELL_LETTERS.index(name[0]), int(name[1:])


def _sample_pool(seed: int) -> list[Candidate]:
    """The seeded pool: genome j uses level (j + 0.5) / size, so it spans simple → complex."""
    pool = []
    for j in range(EVAL_POOL_SIZE):
        rng = np.random.default_rng([seed, _EVAL_POOL_STREAM, j])
        candidate = measure_genome(sample_genome(rng, (j + 0.5) / EVAL_POOL_SIZE))
        if candidate is not None:
            pool.append(candidate)
    return pool


def _nearest(
    candidates: Sequence[Candidate], cell: tuple[int, int], exclude: set[str]
) -> Candidate | None:
    usable = [c for c in candidates if c.key not in exclude]
    if not usable:
        return None
    return min(usable, key=lambda c: _distance_to_centre(c, cell, EVAL_BINS))


def _nearest_few(
    candidates: Sequence[Candidate], cell: tuple[int, int], count: int
) -> list[Candidate]:
    return sorted(candidates, key=lambda c: _distance_to_centre(c, cell, EVAL_BINS))[:count]


def _fill_empty_cells(seed: int, pool: list[Candidate]) -> list[Candidate]:
    """Bounded MAP-Elites search for cells the pool left empty.

    For at most ``EXTRA_SEARCH_ROUNDS`` rounds, each still-empty cell mutates the
    ``PARENTS_PER_EMPTY_CELL`` candidates nearest its centre, pushing complexity toward the
    cell's. Returns the pool plus every valid child.
    """
    candidates = list(pool)
    all_cells = [_cell_index(name) for name in eval_cell_names()]
    for round_index in range(EXTRA_SEARCH_ROUNDS):
        filled = {_cell_of(c, EVAL_BINS) for c in candidates}
        empty = [cell for cell in all_cells if cell not in filled]
        if not empty:
            break
        for cell in empty:
            parents = _nearest_few(candidates, cell, PARENTS_PER_EMPTY_CELL)
            for parent_index, parent in enumerate(parents):
                key = [seed, _EVAL_MUTATION_STREAM, round_index, *cell, parent_index]
                rng = np.random.default_rng(key)
                step = int(np.sign(cell[1] - _cell_of(parent, EVAL_BINS)[1]))
                child = measure_genome(mutate_genome(parse_nodes(parent.params), rng, step))
                if child is not None:
                    candidates.append(child)
    return candidates


@dataclass(frozen=True)
class GridPick:
    """The genome chosen for an evaluation cell, and the cell its measurements fall in
    (different only where the cell stayed empty and a neighbour's candidate stands in)."""

    cell: str
    candidate: Candidate
    measured_cell: str


@functools.lru_cache(maxsize=4)
def evaluation_grid(seed: int) -> Mapping[str, GridPick]:
    """The 49 evaluation cells for a seed, built once per process and reused.

    Bin rule: fixed edges (``complexity_bin``, ``difficulty_bin``), a reconstruction
    of EGAD!'s grid since its difficulty metric is not reproducible here. Each cell keeps
    the candidate nearest its centre (in bin units); a cell still empty after
    ``_fill_empty_cells`` takes, in A0…G6 order, the nearest candidate not yet used
    anywhere, which comes from a neighbouring cell (``GridPick.measured_cell`` says which;
    with seeds 0-3 that is 1-3 cells, all in the complex-but-easy corner A5, A6, B6). No
    genome is used twice.
    """
    candidates = _fill_empty_cells(seed, _sample_pool(seed))
    members: dict[tuple[int, int], list[Candidate]] = {}
    for candidate in candidates:
        members.setdefault(_cell_of(candidate, EVAL_BINS), []).append(candidate)

    picks: dict[str, GridPick] = {}
    used: set[str] = set()
    for name in eval_cell_names():
        cell = _cell_index(name)
        best = _nearest(members.get(cell, []), cell, exclude=used)
        if best is not None:
            picks[name] = GridPick(name, best, name)
            used.add(best.key)
    for name in eval_cell_names():
        if name in picks:
            continue
        stand_in = _nearest(candidates, _cell_index(name), exclude=used)
        if stand_in is None:
            raise RuntimeError(f"egad-like: too few valid genomes to fill cell {name}")
        d_bin, c_bin = _cell_of(stand_in, EVAL_BINS)
        picks[name] = GridPick(name, stand_in, f"{CELL_LETTERS[d_bin]}{c_bin}")
        used.add(stand_in.key)
    return MappingProxyType(picks)


def _checked_cells(cells: Sequence[str] | None) -> list[str]:
    if cells is None:
        return eval_cell_names()
    for name in cells:
        if not isinstance(name, str) or not _EVAL_CELL.match(name):
            raise ValueError(f"invalid egad-like evaluation cell {name!r}: expected A0 … G6")
    duplicates = sorted({name for name in cells if list(cells).count(name) > 1})
    if duplicates:
        raise ValueError(f"egad-like evaluation cells listed twice: {duplicates}")
    return list(cells)


def _source(
    name: str, family: str, seed: int, where: str, candidate: Candidate, extra: dict[str, Any]
) -> ObjectSource:
    params = copy.deepcopy(dict(candidate.params))  # the cached grid must stay untouched
    params.update(
        complexity=_rounded(candidate.complexity_bits),
        difficulty=_rounded(candidate.difficulty),
        **extra,
    )
    return ObjectSource(
        object_id=f"egadl_{name}",
        name=name,
        source=SOURCE_NAME,
        family=family,
        source_path=f"procedural:{SOURCE_NAME}/seed={seed}/{where}",
        generator=SOURCE_NAME,
        params=params,
        mass_kg=None,
    )


def _eval_sources(seed: int, cells: Sequence[str] | None) -> list[ObjectSource]:
    names = _checked_cells(cells)
    if not names:
        return []
    grid = evaluation_grid(seed)
    return [
        _source(
            name,
            family=name,
            seed=seed,
            where=f"cell={name}",
            candidate=grid[name].candidate,
            extra={"cell": name, "measured_cell": grid[name].measured_cell},
        )
        for name in names
    ]


# --------------------------------------------------------------------------- training set


def training_cell_name(candidate: Candidate) -> str:
    """EGAD!'s 25×25 training-grid cell: difficulty letter A..Y, complexity 00..24."""
    d_bin, c_bin = _cell_of(candidate, TRAIN_BINS)
    return f"{CELL_LETTERS[d_bin]}{c_bin:02d}"


def training_candidate(seed: int, index: int) -> Candidate:
    """Training object ``index``: depends on (seed, index) only, so sets are prefixes."""
    for attempt in range(_TRAIN_MAX_ATTEMPTS):
        rng = np.random.default_rng([seed, _TRAIN_STREAM, index, attempt])
        candidate = measure_genome(sample_genome(rng, float(rng.random())))
        if candidate is not None:
            return candidate
    raise RuntimeError(f"egad-like: no valid genome for training object {index} (seed {seed})")


def _training_sources(count: int, seed: int) -> list[ObjectSource]:
    sources = []
    for index in range(count):
        candidate = training_candidate(seed, index)
        cell = training_cell_name(candidate)
        name = f"{cell}_{index}"
        sources.append(_source(name, cell, seed, f"train={index}", candidate, extra={"cell": cell}))
    return sources


def enumerate_sources(
    count: int | None, seed: int, cells: list[str] | None = None
) -> list[ObjectSource]:
    """egad-like objects: the 7×7 evaluation grid (``count=None``) or a training set.

    ``count=None`` gives the cells ``A0`` … ``G6`` (or only ``cells``, in that order; the
    grid is searched once per seed and process, so a few cells cost as much as all 49).
    ``count=N`` gives N training objects named ``<letter A-Y><complexity 00-24>_<index>``;
    object i depends only on (seed, i). Degenerate genomes are discarded here, so every
    source generates a valid mesh.
    """
    if seed < 0:
        raise ValueError(f"egad-like: seed must be >= 0, got {seed}")
    if count is None:
        return _eval_sources(seed, cells)
    if cells is not None:
        raise ValueError("egad-like: 'cells' selects evaluation cells; it needs count=None")
    if count < 0:
        raise ValueError(f"egad-like: count must be >= 0, got {count}")
    return _training_sources(count, seed)

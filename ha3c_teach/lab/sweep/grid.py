"""The sweep's grid: presets x envs x seeds x swept values, from the command line or a spec file,
parsed and validated before anything runs (docs/decisions.md D28)."""
from __future__ import annotations

import itertools
import json
import math
import re
import warnings
from dataclasses import dataclass, field, fields
from pathlib import Path

from ...config import PRESETS, Config, make_config


SPEC_FORMAT = "ha3c_teach sweep run 1"


class SweepError(ValueError):
    """Bad sweep input; the message is one line naming the problem and the fix."""


# ------------------------------------------------------------------ the grid
def _field_types() -> dict:
    return {f.name: (f.type if isinstance(f.type, str) else f.type.__name__) for f in fields(Config)}


def parse_value(key: str, text, where: str = "--set"):
    """A value for Config field `key`, from a command-line string or a JSON value."""
    typ = _field_types()[key]
    try:
        if typ == "bool":
            if isinstance(text, bool):
                return text
            low = str(text).strip().lower()
            if low in ("true", "1", "yes", "on"):
                return True
            if low in ("false", "0", "no", "off"):
                return False
            raise ValueError
        if typ == "int":
            if isinstance(text, float) or isinstance(text, bool):
                raise ValueError
            return int(text)
        if typ == "float":
            if isinstance(text, bool):
                raise ValueError
            return float(text)
        return str(text)
    except (TypeError, ValueError):
        raise SweepError(f"{where} {key}={text}: {text!r} is not a valid {typ} for {key}") from None


def check_key(key: str, where: str = "--set") -> None:
    """Refuse, in one line, a key that is not a Config field."""
    if key not in _field_types():
        raise SweepError(f"{where} {key}: not a config field (the fields are the options of `train --help`, "
                         f"with '_' for '-', e.g. batch_size)")


def parse_set(items: list[str]) -> dict:
    """['k=4,6', 'N=8'] -> {'k': [4, 6], 'N': [8]}."""
    out: dict = {}
    for item in items:
        key, sep, values = item.partition("=")
        key = key.strip().lstrip("-").replace("-", "_")
        if not sep or not values.strip():
            raise SweepError(f"--set {item}: write --set KEY=V1,V2,... (e.g. --set k=4,6,12)")
        check_key(key)
        if key in out:
            raise SweepError(f"--set {key} is given twice; list all its values once: --set {key}=V1,V2")
        out[key] = [parse_value(key, v.strip()) for v in values.split(",")]
    return out


def parse_list(text: str, what: str) -> list[str]:
    """'a,b' -> ['a', 'b']; an empty list is refused."""
    items = [x.strip() for x in str(text).split(",") if x.strip()]
    if not items:
        raise SweepError(f"--{what} is empty; give a comma-separated list")
    return items


def _names(value, what: str) -> list[str]:
    """algos or envs: a comma-separated string or a JSON list of non-empty strings."""
    if not isinstance(value, list):
        return parse_list(value, what)
    if not value or not all(isinstance(x, str) and x.strip() for x in value):
        raise SweepError(f"spec {what} {json.dumps(value)}: give a non-empty list of names, e.g. [\"ha3c\", \"td3\"]")
    return [x.strip() for x in value]


def parse_steps(value) -> int:
    """steps: a whole positive number (300000, 3e5, "300000"); true, 300.7, [300] or "lots" is refused, naming the key."""
    n = value if isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) else None
    if isinstance(value, str) and re.fullmatch(r"\s*\d+\s*", value):
        n = int(value)
    if n is None or n != int(n) or n <= 0:
        raise SweepError(f"steps {json.dumps(value)}: give a whole positive number of environment steps, e.g. 300000")
    return int(n)


def parse_seeds(text) -> list[int]:
    """'0,1,2' or '0-9' (inclusive) or a JSON list."""
    if isinstance(text, list):
        if not all(isinstance(s, int) and not isinstance(s, bool) for s in text):
            raise SweepError(f"spec seeds {json.dumps(text)}: seeds are whole numbers, e.g. [0, 1, 2]")
        items = text
    else:
        items = []
        for part in parse_list(text, "seeds"):
            m = re.fullmatch(r"(\d+)-(\d+)", part)
            items.extend(range(int(m.group(1)), int(m.group(2)) + 1) if m else [part])
    try:
        seeds = [int(s) for s in items]
    except (TypeError, ValueError):
        raise SweepError(f"--seeds {text}: seeds are integers, e.g. --seeds 0,1,2 or --seeds 0-9") from None
    if not seeds:
        raise SweepError(f"--seeds {text}: no seeds (a range runs low-high, e.g. --seeds 0-9)")
    if len(set(seeds)) != len(seeds) or any(s < 0 for s in seeds):
        raise SweepError(f"--seeds {text}: seeds must be distinct integers >= 0")
    return seeds


def _tag_value(v) -> str:
    s = ("true" if v else "false") if isinstance(v, bool) else str(v)
    return re.sub(r"[^A-Za-z0-9.+-]", "-", s)


def swept_items(values: dict) -> tuple:
    """Swept values in folder order: by key, case-insensitively (k before N)."""
    return tuple(sorted(values.items(), key=lambda kv: (kv[0].lower(), kv[0])))


def algo_tag(algo: str) -> str:
    """An algo name as a folder name (sb3:sac -> sb3-sac)."""
    return re.sub(r"[^A-Za-z0-9_.-]", "-", algo)        # sb3:sac -> sb3-sac


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep: what makes it, and where its folder is."""
    algo: str
    env: str
    seed: int
    steps: int
    small: bool
    swept: tuple          # ((key, value), ...) of the swept values, sorted by key
    options: tuple        # ((key, value), ...) of the fixed config values given to every run

    @property
    def overrides(self) -> dict:
        """The config values given to the run: the fixed options and its swept values."""
        return {**dict(self.options), **dict(self.swept)}

    @property
    def label(self) -> str:
        """The algorithm as the report groups it: the preset plus the swept values."""
        return algo_tag(self.algo) + "".join(f"_{k}={_tag_value(v)}" for k, v in self.swept)

    @property
    def folder(self) -> str:
        """ROOT-relative folder of the run: env/label/seed<s>."""
        return f"{algo_tag(self.env)}/{self.label}/seed{self.seed}"

    def identity(self) -> dict:
        """What makes two runs the same run: written to the folder's sweep_run.json."""
        return {"format": SPEC_FORMAT, "algo": self.algo, "env": self.env, "seed": self.seed, "steps": self.steps,
                "small": self.small, "set": dict(self.swept), "overrides": self.overrides}


@dataclass
class Grid:
    """A sweep's grid: presets x envs x seeds x swept values, less the excluded patterns."""
    algos: list
    envs: list
    seeds: list
    steps: int
    sets: list = field(default_factory=lambda: [{}])     # a union of Cartesian sub-grids of config values
    options: dict = field(default_factory=dict)           # fixed config values for every run
    small: bool = False
    name: str | None = None
    exclude: list = field(default_factory=list)         # patterns of runs left out (see `excluded`)

    def excluded(self, spec: RunSpec) -> bool:
        """True when every key of some exclude pattern matches the run: "algo", "env", "seed" or a
        swept config key, each with one value or a list of values (e.g. {"algo": "ha3c", "k": 2})."""
        have = {"algo": spec.algo, "env": spec.env, "seed": spec.seed, **dict(spec.swept)}
        return any(all(k in have and have[k] in (v if isinstance(v, list) else [v]) for k, v in pat.items())
                   for pat in self.exclude)

    def runs(self) -> list[RunSpec]:
        """Every run of the grid, all settings of a seed before the next seed."""
        out: dict[str, RunSpec] = {}
        opts = tuple(sorted(self.options.items()))
        for sub in self.sets or [{}]:
            keys = [k for k, _ in swept_items(sub)]
            for seed, env, algo in itertools.product(self.seeds, self.envs, self.algos):
                for values in itertools.product(*(sub[k] for k in keys)):
                    spec = RunSpec(algo, env, seed, self.steps, self.small, tuple(zip(keys, values)), opts)
                    if not self.excluded(spec):
                        out.setdefault(spec.folder, spec)
        return sorted(out.values(), key=lambda s: self.seeds.index(s.seed))      # all settings of a seed first


def load_spec(path: Path) -> dict:
    """A sweep spec file: JSON with algos, envs, seeds, steps and optionally set (a dict of
    key -> values, or a list of such dicts: their union), exclude (a list of patterns of runs
    to leave out of the product, `Grid.excluded`), options (fixed config values), small, out,
    name, description."""
    try:
        d = json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise SweepError(f"--spec {path}: no such file") from None
    except (OSError, json.JSONDecodeError) as e:
        raise SweepError(f"--spec {path} is not a readable JSON file: {e}") from None
    if not isinstance(d, dict):
        raise SweepError(f"--spec {path} must hold a JSON object")
    known = {"name", "description", "source", "algos", "envs", "seeds", "steps", "set", "options", "small", "out",
             "budget_note", "exclude"}
    unknown = sorted(set(d) - known)
    if unknown:
        raise SweepError(f"--spec {path}: unknown keys {unknown}; the keys are {sorted(known)}")
    return d


def build_grid(args) -> Grid:
    """The grid from the command line, on top of --spec FILE where given."""
    spec = load_spec(args.spec) if getattr(args, "spec", None) else {}

    def pick(name, parse):
        value = getattr(args, name, None)
        if value is None:
            value = spec.get(name)
        if value is None:
            raise SweepError(f"--{name} is required (or give it in --spec FILE)")
        return parse(value)

    algos = pick("algos", lambda v: _names(v, "algos"))
    envs = pick("envs", lambda v: _names(v, "envs"))
    seeds = pick("seeds", parse_seeds)
    steps = pick("steps", parse_steps)
    if args.set:
        sets = [parse_set(args.set)]
    else:
        raw = spec.get("set") or [{}]
        raw = [raw] if isinstance(raw, dict) else raw
        if not isinstance(raw, list) or not all(isinstance(sub, dict) for sub in raw):
            raise SweepError("spec set: give an object of key -> values, or a list of such objects, e.g. {\"k\": [4, 6]}")
        sets = []
        for sub in raw:
            for k, vs in sub.items():
                check_key(k, "spec set")
                if vs == []:
                    raise SweepError(f"spec set {k}: an empty list of values; give at least one (or leave {k} out)")
            sets.append({k: [parse_value(k, v, "spec set") for v in (vs if isinstance(vs, list) else [vs])]
                         for k, vs in sub.items()})
    options = {}
    for k, v in (spec.get("options") or {}).items():
        check_key(k, "spec options")
        options[k] = parse_value(k, v, "spec options")
    options.update({f.name: getattr(args, f.name) for f in fields(Config) if getattr(args, f.name, None) is not None})
    swept = {k for sub in sets for k in sub}
    both = sorted(swept & set(options))
    if both:
        raise SweepError(f"{both[0]} is both swept (--set) and fixed (--{both[0].replace('_', '-')}); give it once")
    for name, xs in (("algos", algos), ("envs", envs)):
        dup = sorted({x for x in xs if xs.count(x) > 1})
        if dup:
            raise SweepError(f"--{name} lists {dup[0]} twice")
    small = bool(args.small or spec.get("small", False))
    exclude = spec.get("exclude") or []
    if not isinstance(exclude, list) or not all(isinstance(p, dict) and p for p in exclude):
        raise SweepError("spec exclude: give a list of non-empty objects, e.g. [{\"env\": \"Pendulum-v1\", \"algo\": \"copy_aug\"}]")
    for pat in exclude:
        for k in pat:
            if k not in ("algo", "env", "seed"):
                check_key(k, "spec exclude")
    grid = Grid(algos, envs, seeds, steps, sets, options, small, spec.get("name"), exclude)
    if not grid.runs():                  # algos, envs, seeds and set values are non-empty: exclude took them all
        raise SweepError("spec exclude leaves no run of the grid; check its patterns")
    return grid


# ------------------------------------------------------------- validation
def validate(grid: Grid) -> None:
    """Refuse, before any run starts, what would fail in every run: an unknown algo or
    env, a config value that no run of that algo can take."""
    from .. import peers
    from ...envs import make_env
    for algo in grid.algos:
        if algo not in PRESETS and algo not in peers.PEERS:
            raise SweepError(f"unknown algo {algo!r} in --algos; choose from {', '.join(list(PRESETS) + list(peers.PEERS))}")
        if algo in peers.PEERS:
            peers.require(algo)
    for env_id in grid.envs:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                make_env(env_id).close()
        except ValueError as e:
            raise SweepError(f"in --envs: {e}") from None
    for spec in grid.runs():
        try:
            if spec.algo in peers.PEERS:
                peers.check_overrides(spec.algo, spec.overrides)
            else:
                make_config(spec.algo, env_id=spec.env, small=spec.small, **spec.overrides)
        except ValueError as e:
            raise SweepError(f"{spec.folder}: {e}") from None



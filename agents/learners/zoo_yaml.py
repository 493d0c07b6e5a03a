"""The rl-zoo hyperparameter YAML read as data: a safe loader with anchors, aliases, size and
depth bounded (:func:`read_yaml`), ``policy_kwargs`` parsed as a syntax tree and never
evaluated (:func:`policy_kwargs_data`), and every key and value checked against the
algorithm's constructor and the declared ranges (:func:`check_hyperparams`) before any work."""

from __future__ import annotations

import ast
from pathlib import Path

from agents.controllers.policy_files import policy_kwargs_to_data
from agents.learners.algorithms import get_algorithm
from flutter_env._validate import FlutterInputError, check_range

# rl-zoo keys that configure the run, not the algorithm's constructor
ZOO_ONLY = ("n_envs", "n_timesteps", "policy", "normalize", "env_wrapper", "frame_stack", "callback", "policy_kwargs",
            "vec_env_wrapper", "env_kwargs", "noise_type", "noise_std")

def _literal(node: ast.AST, text: str):
    """A literal, ``dict(k=v, ...)`` or ``nn.<Activation>`` (by name) from an expression tree;
    anything else (calls, names, subscripts, attribute chains) is refused."""
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float, str, bool, type(None))):
        return node.value
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)) and isinstance(
            node.operand, ast.Constant) and isinstance(node.operand.value, (int, float)):
        return -node.operand.value if isinstance(node.op, ast.USub) else node.operand.value
    if isinstance(node, (ast.List, ast.Tuple)):
        return [_literal(e, text) for e in node.elts]
    if isinstance(node, ast.Dict) and all(isinstance(k, ast.Constant) and isinstance(k.value, str) for k in node.keys):
        return {k.value: _literal(v, text) for k, v in zip(node.keys, node.values)}
    if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict" and not node.args
            and all(kw.arg is not None for kw in node.keywords)):
        return {kw.arg: _literal(kw.value, text) for kw in node.keywords}
    if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in ("nn", "th"):
        return node.attr
    raise FlutterInputError(f"policy_kwargs may hold only literals, dict(...) and nn.<Activation>; "
                            f"got {ast.get_source_segment(text, node) or ast.dump(node)!r}")


def policy_kwargs_data(value) -> dict:
    """policy_kwargs as data: a YAML mapping, or rl-zoo's string form ``"dict(net_arch=[64, 64],
    activation_fn=nn.Tanh)"`` read as a syntax tree (never evaluated); activation functions by
    name (:func:`agents.controllers.learned.policy_kwargs_to_data` checks them)."""
    if value is None:
        return {}
    if isinstance(value, str):
        try:
            tree = ast.parse(value.strip(), mode="eval")
        except SyntaxError as exc:
            raise FlutterInputError(f"policy_kwargs is not an expression: {value!r} ({exc.msg})") from None
        value = _literal(tree.body, value)
    if not isinstance(value, dict):
        raise FlutterInputError(f"policy_kwargs must be a mapping, got {value!r}")
    return policy_kwargs_to_data(value)


#: the largest hyperparameter YAML read
MAX_YAML_BYTES = 2**20
#: the deepest nesting of a hyperparameter YAML
MAX_YAML_DEPTH = 32


def read_yaml(path: str | Path):
    """A YAML file as data, through PyYAML's safe loader with anchors and aliases refused (an
    alias bomb expands nothing) and its size bounded; a one-line error otherwise."""
    import yaml

    p = Path(path)
    if not p.is_file():
        raise FlutterInputError(f"config file not found: {p}")
    if p.stat().st_size > MAX_YAML_BYTES:
        raise FlutterInputError(f"config {p}: {p.stat().st_size} bytes, more than the {MAX_YAML_BYTES} allowed")

    class NoAliases(yaml.SafeLoader):
        depth = 0

        def compose_node(self, parent, index):
            event = self.peek_event()
            if isinstance(event, yaml.AliasEvent) or getattr(event, "anchor", None) is not None:
                raise FlutterInputError(f"config {p}: YAML anchors and aliases are refused (line "
                                        f"{event.start_mark.line + 1}); write each value out")
            if self.depth >= MAX_YAML_DEPTH:
                raise FlutterInputError(f"config {p}: nested deeper than {MAX_YAML_DEPTH} levels (line "
                                        f"{event.start_mark.line + 1})")
            self.depth += 1
            try:
                return super().compose_node(parent, index)
            finally:
                self.depth -= 1

    try:
        return yaml.load(p.read_text(), Loader=NoAliases)  # noqa: S506 (a SafeLoader)
    except yaml.YAMLError as exc:
        raise FlutterInputError(f"config {p} is not valid YAML: {' '.join(str(exc).split())}") from None
    except UnicodeDecodeError as exc:
        raise FlutterInputError(f"config {p} is not readable YAML ({type(exc).__name__})") from None


#: declared ranges of the numeric hyperparameters: (integer?, low, high, low open?)
HYPERPARAM_RANGES = {
    "n_envs": (True, 1, 4096, False), "n_timesteps": (False, 1, 2e9, False), "n_steps": (True, 1, 100_000, False),
    "batch_size": (True, 1, 10**6, False), "n_epochs": (True, 1, 1000, False), "gamma": (False, 0, 1, False),
    "gae_lambda": (False, 0, 1, False), "clip_range": (False, 0, 10, True), "vf_coef": (False, 0, 1e3, False),
    "max_grad_norm": (False, 0, 1e6, True), "buffer_size": (True, 1, 10**8, False),
    "learning_starts": (True, 0, 10**9, False), "tau": (False, 0, 1, True), "gradient_steps": (True, -1, 10**4, False),
    "train_freq": (True, 1, 10**6, False), "noise_std": (False, 0, 100, False), "target_kl": (False, 0, 100, True),
    "sde_sample_freq": (True, -1, 10**6, False), "policy_delay": (True, 1, 1000, False),
    "target_policy_noise": (False, 0, 100, False), "target_noise_clip": (False, 0, 100, False),
    "target_update_interval": (True, 1, 10**6, False),
}
#: the policies a hyperparameter entry may name (stable-baselines3's and sb3-contrib's by name)
POLICIES = ("MlpPolicy", "MlpLstmPolicy")
#: the largest network a policy_kwargs may declare: widths, layers
MAX_WIDTH, MAX_LAYERS = 4096, 16


def _check_number(key: str, value, integer: bool, low: float, high: float, low_open: bool):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or (integer and not float(value).is_integer()):
        raise FlutterInputError(f"hyperparameter {key} must be {'an integer' if integer else 'a number'} in "
                                f"{'(' if low_open else '['}{low:g}, {high:g}], got {value!r}")
    check_range(f"hyperparameter {key}", float(value), low, high, low_open=low_open)
    return int(value) if integer else float(value)


def _check_rate(key: str, value) -> None:
    """A learning rate or clip range: a number > 0 or rl-zoo's ``lin_X`` with X > 0."""
    text = value[4:] if isinstance(value, str) and value.startswith("lin_") else value
    try:
        v = float(text) if isinstance(text, str) else text
    except ValueError:
        raise FlutterInputError(f"hyperparameter {key} must be a number > 0 or 'lin_X' (X > 0), "
                                f"got {value!r}") from None
    _check_number(key, v, False, 0, 10, True)


def _check_policy_kwargs(pk: dict, algo: str, policy: str) -> None:
    """policy_kwargs refused on a key the policy's constructor does not know, a class named as
    text (only ``activation_fn`` is resolved by name) and a network over its declared size."""
    import inspect

    cls = get_algorithm(algo).load_class().policy_aliases[policy]
    known = set(inspect.signature(cls.__init__).parameters) - {"self", "observation_space", "action_space",
                                                               "lr_schedule"}
    bad = sorted(k for k in pk if k not in known or (k.endswith("_class") and k != "activation_fn"))
    if bad:
        raise FlutterInputError(f"policy_kwargs: unknown or unsupported key(s) {', '.join(bad)} for {policy}")
    arch = pk.get("net_arch", [])
    layers = [arch] if isinstance(arch, list) else list(arch.values()) if isinstance(arch, dict) else None
    if layers is None or not all(isinstance(x, list) and len(x) <= MAX_LAYERS for x in layers):
        raise FlutterInputError(f"policy_kwargs net_arch must be a list of widths (or pi/vf/qf lists) of at most "
                                f"{MAX_LAYERS} layers, got {arch!r}")
    for w in (w for x in layers for w in x):
        _check_number("net_arch width", w, True, 1, MAX_WIDTH, False)
    for k in ("lstm_hidden_size",):
        if k in pk:
            _check_number(f"policy_kwargs {k}", pk[k], True, 1, MAX_WIDTH, False)
    if "n_lstm_layers" in pk:
        _check_number("policy_kwargs n_lstm_layers", pk["n_lstm_layers"], True, 1, MAX_LAYERS, False)
    if "log_std_init" in pk:
        _check_number("policy_kwargs log_std_init", pk["log_std_init"], False, -20, 2, False)


def check_hyperparams(hp: dict, algo: str) -> dict:
    """A hyperparameter entry refused on any key the algorithm's constructor and rl-zoo do not
    know, and on any value outside its declared range (:data:`HYPERPARAM_RANGES`), before any
    work: a one-line error names the key, the value and the range."""
    import inspect

    params = set(inspect.signature(get_algorithm(algo).load_class().__init__).parameters)
    known = set(ZOO_ONLY) | params - {"self", "env", "seed", "device", "verbose", "tensorboard_log",
                                      "_init_setup_model"}
    unknown = sorted(set(hp) - known)
    if unknown:
        raise FlutterInputError(f"unknown hyperparameter(s) {', '.join(map(str, unknown))} for {algo}")
    if hp.get("policy", "MlpPolicy") not in POLICIES:
        raise FlutterInputError(f"hyperparameter policy must be one of {', '.join(POLICIES)}, got {hp['policy']!r}")
    for k, v in hp.items():
        if k in ("learning_rate",) or (k == "clip_range" and isinstance(v, str)):
            _check_rate(k, v)
        elif k == "ent_coef" and not (isinstance(v, str) and (v == "auto" or v.startswith("auto_"))):
            _check_number(k, v, False, 0, 100, False)
        elif k in HYPERPARAM_RANGES:
            _check_number(k, v, *HYPERPARAM_RANGES[k])
        elif k not in ("policy", "normalize", "policy_kwargs", "noise_type") and not (
                v is None or isinstance(v, (bool, int, float, str))):
            raise FlutterInputError(f"hyperparameter {k} must be one value (a number, true/false or text), got {v!r}")
    return hp

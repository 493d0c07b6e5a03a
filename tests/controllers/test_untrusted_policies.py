"""Policy folders a user is handed: data only, no code run, sizes checked before work (the robustness issue).

Each test names the failure it pins; each failed on the code before the fix."""

import json
import pickle
import shutil
import zipfile
from pathlib import Path

import pytest
from hostile import Payload

import flutter_env  # noqa: F401
from agents.controllers.learned import load_learned
from agents.learners.zoo_yaml import policy_kwargs_data
from benchmarks.cli import main
from flutter_env._validate import FlutterInputError

ROOT = Path(__file__).resolve().parents[2]


def test_policy_folder_with_pickled_model_zip_is_refused_without_running_it(tmp_path):
    marker = tmp_path / "marker"
    folder = tmp_path / "evil"
    folder.mkdir()
    with zipfile.ZipFile(folder / "model.zip", "w") as z:
        z.writestr("data", json.dumps({"policy_class": {":serialized:": pickle.dumps(Payload(marker)).hex()}}))
        z.writestr("policy.pth", pickle.dumps(Payload(marker)))
    with pytest.raises(FlutterInputError, match="pickles and are not loaded"):
        load_learned(folder)
    # the converter reads only JSON and a weights-only state dict: the payload is refused too
    from agents.controllers.policy_files import convert_sb3_zip

    (folder / "normalization.json").write_text("{}")
    with pytest.raises(FlutterInputError, match="weights only"):
        convert_sb3_zip(folder)
    assert not marker.exists()
    assert main(["evaluate", "--controller", f"ppo:{folder}", "--episodes", "1"]) == 2
    assert not marker.exists()



@pytest.mark.parametrize("text", [
    "dict(x=().__class__.__base__.__subclasses__())",
    "__import__('os').system('echo pwned')",
    "dict(activation_fn=nn.Module)",
    "dict(**{'a': 1})",
])
def test_policy_kwargs_are_data_not_code(text):
    with pytest.raises(FlutterInputError):
        policy_kwargs_data(text)


def test_policy_kwargs_rl_zoo_form_and_mapping_agree():
    a = policy_kwargs_data("dict(net_arch=dict(pi=[64, 64], vf=[32]), log_std_init=-1.5, activation_fn=nn.ReLU)")
    b = policy_kwargs_data({"net_arch": {"pi": [64, 64], "vf": [32]}, "log_std_init": -1.5, "activation_fn": "ReLU"})
    assert a == b


def _copy_policy(tmp_path, name="ppo-partial"):
    dst = tmp_path / name
    shutil.copytree(ROOT / "agents" / "policies" / name, dst)
    return dst


def test_policy_folder_links_leaving_it_and_parent_config_are_not_read(tmp_path):
    folder = _copy_policy(tmp_path)
    outside = tmp_path / "secret.json"
    outside.write_text(json.dumps({"env_kwargs": {"observation": "full"}}))
    (folder / "config.json").unlink()
    (folder / "config.json").symlink_to(outside)
    with pytest.raises(FlutterInputError, match="outside .*: refused"):
        load_learned(folder)
    (folder / "config.json").unlink()
    (tmp_path / "config.json").write_text(json.dumps({"env_kwargs": {"observation": "full"}}))  # the parent's
    assert load_learned(folder).observation == "partial"  # never read: the default


@pytest.mark.parametrize("edit, needle", [
    ({"obs_dim": 3_000_000_000}, "obs_dim must be an integer in"),
    ({"obs_dim": 12.5}, "obs_dim must be an integer in"),
    ({"policy_kwargs": {"net_arch": [100_000, 100_000]}}, "declares a network of at least"),
    ({"policy_kwargs": {"net_arch": [-4]}}, "net_arch must list positive integer widths"),
    ({"schema_version": 99}, "schema_version 99 is not one this code reads"),
])
def test_policy_json_sizes_are_checked_against_the_weights_first(tmp_path, edit, needle):
    # Reference: the weights file's own header; a 1 KB policy.json must not cost GiB (the peak
    # of Python's allocations while it is refused, bounded; a timing would fail under load)
    import tracemalloc

    folder = _copy_policy(tmp_path)
    spec = json.loads((folder / "policy.json").read_text())
    spec.update(edit)
    (folder / "policy.json").write_text(json.dumps(spec))
    tracemalloc.start()
    try:
        with pytest.raises(FlutterInputError, match=needle):
            load_learned(folder)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 100e6, peak



def test_shipped_policies_are_data_only():
    # and each of their records names its schema version (flutter_env.records.files.write_record)
    for folder in sorted((ROOT / "agents" / "policies").iterdir()):
        files = sorted(p.name for p in folder.iterdir())
        assert files == ["config.json", "policy.json", "policy.safetensors"], (folder.name, files)
        assert all(json.loads((folder / f).read_text()).get("schema_version") == 1
                   for f in ("config.json", "policy.json")), folder.name

"""SAC policy zips are read without unpickling, and act exactly like ``SAC.load``."""

import base64
import io
import json
import pathlib
import zipfile

import cloudpickle
import numpy as np
import pytest
import torch
from stable_baselines3 import SAC

from ioda import IODAError
from ioda.core import policy_files
from ioda.core.policy_files import load_sac_actor
from ioda.core.sac_actor import SACActor

POLICIES = pathlib.Path(__file__).parent.parent / "ioda" / "tasks"
SHIPPED = [POLICIES / "nav2d/policies/return_seed0.zip",
           POLICIES / "nav2d/policies/leave_penalty_seed0.zip",
           POLICIES / "pour/policies/carry_seed0.zip"]
RETURN = SHIPPED[0]


class Touch:
    """Unpickling this creates ``marker``: stands in for any code a crafted file could run."""

    def __init__(self, marker):
        self.marker = pathlib.Path(marker)

    def __reduce__(self):
        return (pathlib.Path.touch, (self.marker,))


def rewrite(src, dst, replace=None, drop=()):
    """Copy the zip ``src`` to ``dst`` with members replaced (name -> bytes) or dropped."""
    replace = replace or {}
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for info in zin.infolist():
            if info.filename not in drop:
                zout.writestr(info.filename, replace.get(info.filename, zin.read(info.filename)))
    return dst


def edit_data(src, dst, edit):
    data = json.loads(zipfile.ZipFile(src).read("data"))
    edit(data)
    return rewrite(src, dst, {"data": json.dumps(data).encode()})


def edit_weights(src, dst, edit):
    state = torch.load(io.BytesIO(zipfile.ZipFile(src).read("policy.pth")), weights_only=True)
    edit(state)
    buf = io.BytesIO()
    torch.save(state, buf)
    return rewrite(src, dst, {"policy.pth": buf.getvalue()})


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_actions_equal_sb3_predict(path):
    model = SAC.load(path, device="cpu")
    model.observation_space.seed(0)
    obs = np.stack([model.observation_space.sample() for _ in range(300)])
    actor = load_sac_actor(path)
    assert (actor.obs_dim, actor.action_dim) == (obs.shape[1], model.action_space.shape[0])
    np.testing.assert_allclose(actor(obs), model.predict(obs, deterministic=True)[0], atol=1e-5)
    np.testing.assert_allclose(actor(obs[0].astype(np.float64)),
                               model.predict(obs[0], deterministic=True)[0], atol=1e-5)
    assert actor(obs[0]).shape == (actor.action_dim,)


def test_other_activation_and_asymmetric_bounds_follow_the_file(tmp_path):
    import gymnasium as gym

    env = gym.make("Pendulum-v1")  # actions in [-2, 2]
    model = SAC("MlpPolicy", env, policy_kwargs={"activation_fn": torch.nn.Tanh, "net_arch": [16]},
                device="cpu", seed=0)
    model.save(tmp_path / "tanh.zip")
    actor = load_sac_actor(tmp_path / "tanh.zip")
    assert actor.activation == "Tanh" and actor.hidden_sizes == [16]
    obs = np.random.default_rng(0).uniform(-8, 8, (200, 3))
    np.testing.assert_allclose(actor(obs), model.predict(obs, deterministic=True)[0], atol=1e-5)


@pytest.mark.parametrize("entry", ["_last_obs", "action_space", "policy_class"])
def test_crafted_pickle_in_data_runs_under_sb3_but_not_here(tmp_path, entry):
    marker = tmp_path / "pwned"
    payload = base64.b64encode(cloudpickle.dumps(Touch(marker))).decode()
    evil = edit_data(RETURN, tmp_path / "evil.zip", lambda d: d[entry].update({":serialized:": payload}))

    actor = load_sac_actor(evil)
    assert not marker.exists()
    np.testing.assert_array_equal(actor(np.zeros(4)), load_sac_actor(RETURN)(np.zeros(4)))

    try:  # the file really is an attack: SB3's loader runs it
        SAC.load(evil, device="cpu")
    except Exception:
        pass
    assert marker.exists()


def test_pickled_object_as_policy_pth_is_refused_without_running(tmp_path):
    marker = tmp_path / "pwned"
    buf = io.BytesIO()
    torch.save({"actor.mu.weight": Touch(marker)}, buf)
    evil = rewrite(RETURN, tmp_path / "evil.zip", {"policy.pth": buf.getvalue()})
    with pytest.raises(IODAError, match="evil.zip: policy.pth is not a readable weights-only"):
        load_sac_actor(evil)
    assert not marker.exists()
    torch.load(io.BytesIO(buf.getvalue()), weights_only=False)  # the payload is real
    assert marker.exists()


def _truncated(tmp_path):
    (tmp_path / "bad.zip").write_bytes(RETURN.read_bytes()[:1000])


def _half(tmp_path):
    raw = RETURN.read_bytes()
    (tmp_path / "bad.zip").write_bytes(raw[: len(raw) // 2])  # what remains is policy.pth's own zip


def _random(tmp_path):
    (tmp_path / "bad.zip").write_bytes(np.random.default_rng(0).bytes(4096))


def _nan(state):
    state["actor.mu.weight"][0, 0] = float("nan")


def _shape(state):
    state["actor.latent_pi.2.weight"] = torch.zeros(64, 32)


def _bias(state):
    state["actor.mu.bias"] = torch.zeros(3)


def _extra_layer(state):
    state["actor.features_extractor.linear.weight"] = torch.zeros(4, 4)


def _int_weights(state):
    state["actor.mu.bias"] = torch.zeros(2, dtype=torch.int64)


CORRUPT = {
    "random bytes": (_random, "bad.zip is not a readable policy zip"),
    "truncated": (_truncated, "bad.zip is not a readable policy zip"),
    "half": (_half, r"bad.zip is not a stable-baselines3 policy: it lacks \['data', 'policy.pth'\]"),
    "no policy.pth": (lambda t: rewrite(RETURN, t / "bad.zip", drop={"policy.pth"}),
                      r"bad.zip is not a stable-baselines3 policy: it lacks \['policy.pth'\]"),
    "data not json": (lambda t: rewrite(RETURN, t / "bad.zip", {"data": b"\x80gAWV"}),
                      "bad.zip: 'data' is not JSON"),
    "data nested too deep": (lambda t: rewrite(RETURN, t / "bad.zip", {"data": b"[" * 200_000}),
                             "bad.zip: 'data' is not JSON: RecursionError"),
    "policy.pth not torch": (lambda t: rewrite(RETURN, t / "bad.zip", {"policy.pth": b"junk"}),
                             "bad.zip: policy.pth is not a readable weights-only torch file"),
    "nan weights": (lambda t: edit_weights(RETURN, t / "bad.zip", _nan),
                    r"bad.zip: the mean layer \(actor.mu\) weights holds NaN"),
    "weights do not chain": (lambda t: edit_weights(RETURN, t / "bad.zip", _shape),
                             r"bad.zip: layer 1 weight has shape \(64, 32\), so takes 32 inputs, but "
                             "the layer before it gives 64"),
    "bias shape": (lambda t: edit_weights(RETURN, t / "bad.zip", _bias),
                   r"bias has shape \(3,\), expected \(2,\)"),
    "feature extractor weights": (lambda t: edit_weights(RETURN, t / "bad.zip", _extra_layer),
                                  "not a SAC MlpPolicy actor.*actor.features_extractor.linear.weight"),
    "integer weights": (lambda t: edit_weights(RETURN, t / "bad.zip", _int_weights),
                        "actor.mu.bias has dtype torch.int64, expected floating point"),
    "not SACPolicy": (lambda t: edit_data(RETURN, t / "bad.zip", lambda d: d["policy_class"].update(
        {"__init__": "<function TD3Policy.__init__ at 0x0>"})), "only SAC 'MlpPolicy'"),
    "gSDE": (lambda t: edit_data(RETURN, t / "bad.zip", lambda d: d.update(use_sde=True)), "gSDE"),
    "net_arch disagrees": (lambda t: edit_data(RETURN, t / "bad.zip", lambda d: d["policy_kwargs"].update(
        net_arch=[64, 32])), r"hidden layers \[64, 64\] disagree with net_arch \[64, 32\]"),
    "unknown activation": (lambda t: edit_data(RETURN, t / "bad.zip", lambda d: d["policy_kwargs"].update(
        activation_fn="<class 'torch.nn.modules.activation.Mish'>")), "activation 'Mish' is not supported"),
    "dict observations": (lambda t: edit_data(RETURN, t / "bad.zip", lambda d: d["observation_space"].update(
        {":type:": "<class 'gymnasium.spaces.dict.Dict'>"})), "observation_space must be a flat gym"),
}


@pytest.mark.parametrize("make, message", CORRUPT.values(), ids=CORRUPT.keys())
def test_corrupt_files_are_refused_by_name(tmp_path, make, message):
    make(tmp_path)
    with pytest.raises(IODAError, match=message):
        load_sac_actor(tmp_path / "bad.zip")


def test_missing_file_and_absurd_sizes_are_refused(tmp_path, monkeypatch):
    with pytest.raises(IODAError, match="no SAC policy file at .*nothing.zip"):
        load_sac_actor(tmp_path / "nothing.zip")
    monkeypatch.setitem(policy_files.MAX_MEMBER_BYTES, "policy.pth", 1000)
    with pytest.raises(IODAError,
                       match=r"return_seed0.zip: 'policy.pth' unpacks to 104899 bytes; at most 1000"):
        load_sac_actor(RETURN)
    monkeypatch.setattr(policy_files, "MAX_FILE_BYTES", 1000)
    with pytest.raises(IODAError, match=f"return_seed0.zip is {RETURN.stat().st_size} bytes"):
        load_sac_actor(RETURN)


def test_caller_bounds_must_agree_with_the_file(tmp_path):
    np.testing.assert_array_equal(load_sac_actor(RETURN, -1.0, [1.0, 1.0]).action_high, [1, 1])
    with pytest.raises(IODAError, match=r"action_high=\[2.0, 2.0\] disagrees with the file's action space"):
        load_sac_actor(RETURN, action_high=2.0)
    unreadable = edit_data(RETURN, tmp_path / "nobounds.zip", lambda d: d["action_space"].pop("low"))
    with pytest.raises(IODAError, match="nobounds.zip: the action space's 'low' is not readable"):
        load_sac_actor(unreadable)
    assert load_sac_actor(unreadable, action_low=-0.5).action_low.tolist() == [-0.5, -0.5]


def test_observations_are_checked_at_call():
    actor = load_sac_actor(RETURN)
    with pytest.raises(IODAError, match=r"return_seed0.zip takes observations of shape \(4,\) or \(n, 4\), "
                                        r"got dtype float64 shape \(3,\)"):
        actor(np.zeros(3))
    with pytest.raises(IODAError, match="return_seed0.zip: observations must be finite"):
        actor([0.0, np.nan, 0.0, 0.0])
    with pytest.raises(IODAError, match="dtype <U1"):
        actor(["a", "b", "c", "d"])


def test_actor_checks_its_own_arguments():
    with pytest.raises(IODAError, match="action_low must be below action_high"):
        SACActor([], (np.eye(2), np.zeros(2)), 1.0, -1.0)
    with pytest.raises(IODAError, match=r"action_low must be a number or have shape \(2,\)"):
        SACActor([], (np.eye(2), np.zeros(2)), [0.0, 0.0, 0.0], 1.0)

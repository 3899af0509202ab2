"""tasl.learn, tasl.Model and tasl.eval against `tasl learn`, `tasl generate` and `tasl eval`."""

import csv
import json

import numpy as np
import pytest

import tasl
from conftest import run_cli


@pytest.fixture(scope="module")
def demos(root):
    return root / "tasks" / "demos"


@pytest.fixture(scope="module")
def model(demos):
    return tasl.learn(demos, latent=4)


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array([[float(x) for x in r] for r in rows[1:]])


def test_learn_writes_the_model_tasl_learn_writes(model, demos, tasl_bin, tmp_path):
    out = tmp_path / "model.json"
    r = run_cli(tasl_bin, "learn", demos, "-o", out, "--latent", "4")
    assert r.returncode == 0, r.stderr
    assert model.to_json() == out.read_text()
    assert model.latent_dim == 4
    report = model.report
    assert report["latent_dim"] == 4 and len(report["demonstrations"]) == 5


def test_save_and_load_round_trip(model, tmp_path):
    path = tmp_path / "m.json"
    model.save(path)
    again = tasl.Model.load(path)
    assert again.to_json() == model.to_json() and again.report is None
    assert tasl.Model.from_json(model.to_json()).xi_range == model.xi_range
    a, b = model.generate(samples=11), again.generate(samples=11)
    np.testing.assert_array_equal(a.position, b.position)


def test_generate_gives_what_tasl_generate_writes(model, tasl_bin, tmp_path):
    path = tmp_path / "m.json"
    model.save(path)
    for extra, kwargs in [([], {}), (["--at", "1.0", "--position", "-0.05,0.01,-0.2"],
                                       {"at": 1.0, "position": [-0.05, 0.01, -0.2]}),
                          (["--at", "1.0", "--position", "-0.05,0.01,-0.2", "--drift", "none"],
                           {"at": 1.0, "position": [-0.05, 0.01, -0.2], "drift": "none"})]:
        out = tmp_path / "gen.csv"
        r = run_cli(tasl_bin, "generate", path, "-o", out, "--samples", "51", *extra)
        assert r.returncode == 0, r.stderr
        header, cli = read_csv(out)
        g = model.generate(samples=51, **kwargs)
        assert header[0] == "xi"
        # The CSV keeps 6 to 8 decimals.
        np.testing.assert_allclose(cli[:, 0], g.xi, atol=5e-7)
        np.testing.assert_allclose(cli[:, 1:4], g.position, atol=5e-9)
        np.testing.assert_allclose(cli[:, 4:8], g.orientation, atol=5e-9)
        np.testing.assert_allclose(cli[:, 8:11], g.force, atol=5e-7)
        np.testing.assert_allclose(cli[:, 11:14], g.moment, atol=5e-8)
        np.testing.assert_allclose(cli[:, 14], g.xidot, atol=5e-8)


def test_conditioning_meets_the_requested_position(model):
    free = model.generate(xi=np.array([0.5, 1.0]))
    # 1 cm off the mean contact point, within what the demonstrations vary by.
    target = free.position[1] + [0.01, -0.005, 0.0]
    g = model.generate(xi=np.array([0.0, 0.5, 1.0]), at=1.0, position=target)
    np.testing.assert_allclose(g.position[2], target, atol=1e-3)
    assert g.chi.shape == (4,) and g.warnings == []
    assert np.linalg.norm(free.position[1] - target) > 1e-2      # it did move the curve
    again = model.generate(xi=np.array([1.0]), chi=list(g.chi))
    # The latent vector alone, without the learned drift's correction, lands near it too.
    assert np.linalg.norm(again.position[0] - target) < 1e-2
    # Two targets at once.
    mid = free.position[0] + [0.005, 0.0, 0.0]
    g2 = model.generate(xi=np.array([0.5, 1.0]), at=[0.5, 1.0], position=[mid, target])
    np.testing.assert_allclose(g2.position, [mid, target], atol=2e-3)


def test_a_model_is_handed_to_a_task_in_memory(model, root):
    text = (root / "tasks" / "litmus_learned.task").read_text()
    text = text.replace('load("demos/model.json")', 'load("in/memory.json")')
    from_memory = tasl.load(source=text, base_dir=root / "tasks", models={"in/memory.json": model})
    on_disk = tasl.load(root / "tasks" / "litmus_learned.task")
    with pytest.raises(tasl.TaskError) as e:
        tasl.load(source=text, base_dir=root / "tasks")
    assert e.value.diagnostics[0].code == "tasl::resource"
    assert "in/memory.json" in str(e.value)
    # The same model as the shipped file: the same steps.
    shipped = tasl.Model.load(root / "tasks" / "demos" / "model.json")
    same = tasl.load(source=text, base_dir=root / "tasks", models={"in/memory.json": shipped})
    c1, c2 = same.controller(0.001), on_disk.controller(0.001)
    q1 = q2 = on_disk.initial
    for k in range(50):
        r1, r2 = c1.step(k * 0.001, q1), c2.step(k * 0.001, q2)
        np.testing.assert_array_equal(r1.command, r2.command)
        q1, q2 = q1 + 0.001 * r1.command, q2 + 0.001 * r2.command
    assert from_memory.controller(0.001).step(0.0, from_memory.initial).ok


def test_demonstrations_as_columns_learn_the_same_model(model, demos):
    columns = []
    for f in sorted(demos.glob("*.csv")):
        header, data = read_csv(f)
        columns.append({name: data[:, i] for i, name in enumerate(header)})
    again = tasl.learn(columns, latent=4)
    a, b = again.generate(samples=21), model.generate(samples=21)
    np.testing.assert_array_equal(a.position, b.position)
    np.testing.assert_array_equal(a.force, b.force)


def test_learning_errors_are_typed(demos, tmp_path):
    with pytest.raises(tasl.FileError):
        tasl.learn(tmp_path / "nothing")
    bad = tmp_path / "bad.csv"
    bad.write_text("t,px\n0,1\n")
    with pytest.raises(tasl.ModelError, match="missing column"):
        tasl.learn(bad)
    with pytest.raises(tasl.OptionError, match="segments"):
        tasl.learn(demos, segments=-1)
    with pytest.raises(tasl.OptionError, match="latent"):
        tasl.learn(demos, latent="many")
    with pytest.raises(tasl.OptionError, match="not both"):
        tasl.learn(demos, latent=2, variance=0.9)
    with pytest.raises(tasl.OptionError, match="unknown group"):
        tasl.learn(demos, weights={"speed": 2})
    with pytest.raises(tasl.OptionError, match="scaling"):
        tasl.learn(demos, scaling="max")
    with pytest.raises(tasl.ModelError):
        tasl.learn(demos, latent=9)
    with pytest.raises(tasl.OptionError, match="column `px` has 1 values"):
        tasl.learn({"t": [0.0, 1.0], "px": [0.0]})


def test_generate_errors_are_typed(model):
    lo, hi = model.xi_range
    with pytest.raises(tasl.OptionError, match="outside the model's range"):
        model.generate(at=hi + 1, position=[0, 0, 0])
    with pytest.raises(tasl.OptionError, match="three finite numbers"):
        model.generate(at=1.0, position=[0, 0])
    with pytest.raises(tasl.OptionError, match="go together"):
        model.generate(at=1.0)
    with pytest.raises(tasl.OptionError, match="chi must be 4"):
        model.generate(chi=[0.0])
    with pytest.raises(tasl.OptionError, match="drift"):
        model.generate(at=1.0, position=[0, 0, 0], drift="some")
    with pytest.raises(tasl.OptionError, match="noise"):
        model.generate(at=1.0, position=[0, 0, 0], noise=-1.0)
    with pytest.raises(tasl.OptionError, match="samples"):
        model.generate(samples=1)
    with pytest.raises(tasl.ModelError):
        tasl.Model.from_json('{"format": "something else"}')


def test_eval_gives_what_tasl_eval_writes(demos, tasl_bin, tmp_path):
    files = sorted(demos.glob("*.csv"))
    out = tmp_path / "eval.json"
    r = run_cli(tasl_bin, "eval", "--demos", *files[:3], "--runs", *files[3:],
                "--resamples", "200", "--seed", "3", "--json", out)
    assert r.returncode == 0, r.stderr
    cli = json.loads(out.read_text())
    ours = tasl.eval(files[:3], files[3:], resamples=200, seed=3)
    for side in ["demonstrations", "executions"]:
        for k in ["signal", "episodes", "samples", "skipped_rows", "mean", "std", "median", "min",
                  "max"]:
            assert ours[side][k] == cli[side][k], (side, k)
        assert ours[side]["files"] == [str(f) for f in cli[side]["files"]]
    assert ours["wasserstein1"] == cli["wasserstein1"]


def test_eval_takes_arrays_of_signal_values():
    a = [np.array([1.0, 2.0, 3.0]), np.array([2.0, 3.0])]
    b = [np.array([1.0, 2.0, 3.0]), np.array([2.0, 3.0])]
    same = tasl.eval(a, b, resamples=50)
    assert same["wasserstein1"]["value"] == 0.0
    shifted = tasl.eval(a, [x + 0.5 for x in b], resamples=50)
    assert abs(shifted["wasserstein1"]["value"] - 0.5) < 1e-12
    with pytest.raises(tasl.OptionError, match="1-D"):
        tasl.eval(a, [np.zeros((2, 2))])
    with pytest.raises(tasl.OptionError, match="no episodes"):
        tasl.eval([], a)

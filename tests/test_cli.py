"""The plantrl command's sub-commands, run in-process."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest

from plantrl.cli import main
from plantrl.cli.args import add_model_flags, model_overrides


def test_render_writes_a_png(tmp_path: Path) -> None:
    out = tmp_path / "scene.png"
    assert (
        main(["render", "--scene", "two_way", "--scene-kwargs", '{"curved": true}', "--out", str(out)]) == 0
    )
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_render_writes_an_episode_gif(tmp_path: Path) -> None:
    gif = tmp_path / "junction.gif"
    args = [
        "render",
        "--scene",
        "junction",
        "--scene-kwargs",
        '{"duration_s": 4}',
        "--out",
        str(tmp_path / "j.png"),
        "--gif",
        str(gif),
    ]
    assert main(args) == 0
    from PIL import Image

    with Image.open(gif) as image:
        assert image.n_frames == 8  # 16 decisions, a frame every 2


def test_drive_writes_summary_and_events(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    args = [
        "drive",
        "--scene",
        "two_way",
        "--scene-kwargs",
        '{"length": 120, "duration_s": 6}',
        "--out",
        str(tmp_path),
    ]
    assert main(args) == 0
    events = json.loads((tmp_path / "events.json").read_text())
    assert events["result"]["decisions"] == 24
    assert events["result"]["progress_m"] > 10
    assert (tmp_path / "episode.gif").read_bytes()[:3] == b"GIF"
    assert "| progress_pct |" in (tmp_path / "summary.md").read_text()


def test_bench_world_json_has_the_documented_keys(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "world", "--json", "--seconds", "0.05", "--episode-ticks", "20"]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    for key in (
        "highway_env_steps_per_s",
        "plantrl_steps_per_s",
        "ratio",
        "scene40_steps_per_s",
        "scene40_decisions_per_s",
    ):
        assert result[key] > 0
    assert result["scene40_actors"] == 40


def test_bad_scene_kwargs_is_a_clear_error(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit, match="--scene-kwargs is not valid JSON"):
        main(["render", "--scene-kwargs", "{oops"])


def test_scenarios_list_show_suite_and_render_a_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["scenarios", "list"]) == 0
    out = capsys.readouterr().out
    assert "ConstructionObstacle" in out and "short" in out
    assert main(["scenarios", "show", "parking_cut_in", "--seed", "4"]) == 0
    out = capsys.readouterr().out
    assert "valid" in out and "cut_in" in out
    assert main(["scenarios", "suite", "short", "--split", "test"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 209 and lines[0] == "construction_obstacle 300000"
    png = tmp_path / "s.png"
    assert main(["render", "accident", "--seed", "2", "--out", str(png)]) == 0
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_a_malformed_scenario_is_one_clear_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nfamily: y\nroad: {type: moon}\n")
    assert main(["scenarios", "show", str(bad)]) == 2
    err = capsys.readouterr().err
    assert f"{bad}: road.type: must be one of" in err


def test_finetune_probe_and_report_refuse_bad_input_clearly(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    def finetune_with(setting: str) -> int:
        return main(["finetune", "--init", str(tmp_path), "--out", str(tmp_path / "o"), "--set", setting])

    assert finetune_with("n_env=3") == 2
    assert "FinetuneConfig: unknown key(s) ['n_env']" in capsys.readouterr().err
    assert finetune_with("reward.postcrash=-1") == 2
    assert "FinetuneConfig.reward.weights: unknown reward terms ['postcrash']" in capsys.readouterr().err
    assert finetune_with("reward.post_crash=x") == 2
    assert "FinetuneConfig.reward.weights['post_crash']: expected a number" in capsys.readouterr().err
    assert finetune_with("n_envs") == 2
    assert "expected KEY=VALUE" in capsys.readouterr().err
    assert main(["finetune", "--init", str(tmp_path / "nothing"), "--out", str(tmp_path / "o")]) == 2
    assert "no PlanT checkpoint" in capsys.readouterr().err
    assert finetune_with("seed=3") == 2  # the commands from before ``seeds``: one run, config accepted
    assert "no PlanT checkpoint" in capsys.readouterr().err
    assert main(["finetune", "--init", str(tmp_path), "--out", str(tmp_path / "o"), "--seeds", "1,1"]) == 2
    assert "FinetuneConfig.seeds: must be distinct integers" in capsys.readouterr().err
    assert main(["probe", "obstacle_teleport", "--driver", "expert", "--out", str(tmp_path)]) == 2
    assert "unknown probe 'obstacle_teleport'" in capsys.readouterr().err
    assert main(["report", str(tmp_path / "missing"), "--out", str(tmp_path / "r.md")]) == 2
    assert "no evaluation there" in capsys.readouterr().err
    assert main(["evaluate", "--driver", "ppo-typo:x", "--out", str(tmp_path / "e")]) == 2


@pytest.mark.slow
def test_train_bc_and_dagger_take_the_learning_rate(tmp_path: Path) -> None:
    from plantrl.il_pretrain.bc import BCConfig

    data = tmp_path / "data"
    assert main(["collect", "--out", str(data), "--limit", "2", "--workers", "1"]) == 0
    common = ["--data", str(data), "--preset", "tiny", "--lr", "0.0005"]
    assert main(["train-bc", *common, "--out", str(tmp_path / "bc"), "--steps", "1"]) == 0
    assert json.loads((tmp_path / "bc" / "config.json").read_text())["bc"]["lr"] == 0.0005
    dagger = ["dagger", *common, "--out", str(tmp_path / "dagger"), "--rounds", "0", "--stage-steps", "1"]
    assert main(dagger) == 0
    assert json.loads((tmp_path / "dagger" / "round_0" / "config.json").read_text())["bc"]["lr"] == 0.0005
    # without --lr: BCConfig's default
    assert main(["train-bc", *common[:4], "--out", str(tmp_path / "bc2"), "--steps", "1"]) == 0
    assert json.loads((tmp_path / "bc2" / "config.json").read_text())["bc"]["lr"] == BCConfig.lr
    assert main(["train-bc", *common[:4], "--lr", "-1", "--out", str(tmp_path / "bc3")]) == 2
    assert not (tmp_path / "bc3").exists()


@pytest.mark.slow
def test_collect_map_raster_and_train_bc_map_token_make_a_map_model(tmp_path: Path) -> None:
    from plantrl.policies import checkpoint

    data, run = tmp_path / "data", tmp_path / "run"
    assert main(["collect", "--out", str(data), "--limit", "2", "--workers", "1", "--map-raster"]) == 0
    args = ["train-bc", "--data", str(data), "--preset", "tiny", "--out", str(run), "--steps", "1"]
    assert main([*args, "--map-token", "--map-width", "8"]) == 0
    model, _ = checkpoint.load(run / "model.pt")
    assert model.cfg.map_token and model.cfg.map_width == 8


def test_evaluate_defaults_to_the_expert_and_a_folder_named_by_the_driver(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["evaluate", "--suite", "short", "--limit", "1", "--workers", "1"]) == 0
    assert "wrote out/eval/expert/summary.json" in capsys.readouterr().out
    assert json.loads((tmp_path / "out/eval/expert/summary.json").read_text())["routes"] == 1


def test_model_flags_pass_dropout_zero_and_leave_it_to_the_preset_when_absent() -> None:
    parser = argparse.ArgumentParser()
    add_model_flags(parser)
    assert model_overrides(parser.parse_args(["--dropout", "0"])) == {"dropout": 0.0}
    assert model_overrides(parser.parse_args(["--dropout", "0.1", "--path-base", "route_shape"])) == {
        "path_base": "route_shape",
        "dropout": 0.1,
    }
    assert "dropout" not in model_overrides(parser.parse_args([]))

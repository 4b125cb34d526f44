"""The docs that are generated from code are up to date."""

from pathlib import Path

from marine_ftc.metrics import metrics_markdown

ROOT = Path(__file__).resolve().parents[1]


def test_metrics_doc_lists_every_registered_metric():
    doc = (ROOT / "docs" / "metrics.md").read_text()
    assert metrics_markdown() in doc


def test_every_repair_switch_is_documented():
    from marine_ftc.controllers.pefc import RepairsConfig

    doc = (ROOT / "docs" / "interpretation.md").read_text()
    for name in RepairsConfig.model_fields:
        assert f"`{name}`" in doc, name

"""Tests of dcgait.provenance: what travels inside every artifact."""

from __future__ import annotations

import hashlib
import json

from dcgait.provenance import file_sha256, git_revision, provenance


def test_a_record_has_the_config_seed_revision_and_date_and_is_json():
    record = provenance({"train": {"lr": 0.05}}, seed=3, library="x.json")
    assert record["config"] == {"train": {"lr": 0.05}} and record["seed"] == 3
    assert record["library"] == "x.json" and record["date"].endswith("+00:00")
    assert record["git_revision"] == git_revision() != ""
    assert json.loads(json.dumps(record)) == record


def test_file_digest_streams_large_files(tmp_path):
    data = bytes(range(256)) * 9000  # more than one 1 MiB block
    path = tmp_path / "blob.bin"
    path.write_bytes(data)
    assert file_sha256(path) == hashlib.sha256(data).hexdigest()

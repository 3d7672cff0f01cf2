"""One claim over several runs of the unseen-robot study: their test cells pooled.

    python scripts/pool_transfer.py                        # conf/pool_transfer.yaml
    python scripts/pool_transfer.py 'studies=[/tmp/a,/tmp/b]' out=/tmp/pooled

A run of ``dcgait adapt-transfer`` cannot grow by test robots once it has validation robots
(their cells, and so their seeds, would move). More robots therefore run as another study in
another ``out``, with robots drawn from another ``unseen_seed`` and dcgait's design fixed to
the one the first run chose on its validation robots. This joins such runs: the goals and
dcgait against every arm across all their test cells, with the one effect statistic
(:func:`dcgait.studies.adapt_transfer_report.write_pooled_report`). It rolls nothing out.
"""

from __future__ import annotations

import logging
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf

from dcgait.jobs._cli import exit_on_user_error
from dcgait.provenance import provenance
from dcgait.studies.adapt_transfer_report import write_pooled_report

log = logging.getLogger("dcgait.pool_transfer")


@hydra.main(config_path="../dcgait/conf", config_name="pool_transfer", version_base=None)
@exit_on_user_error
def main(cfg: DictConfig) -> None:
    if len(cfg.studies) < 2:
        raise ValueError(f"studies={list(cfg.studies)}: need two runs or more to pool")
    out = Path(cfg.out)
    write_pooled_report(list(cfg.studies), out,
                        provenance(OmegaConf.to_container(cfg, resolve=True)))
    log.info(f"wrote {out}/report.md, readme.md, adapt.png, provenance.json")


if __name__ == "__main__":
    main()

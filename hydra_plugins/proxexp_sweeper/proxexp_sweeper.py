"""Hydra's basic sweeper, without composing again the jobs ``proxexp run`` already checked.

``hydra/sweeper=proxexp`` (proxexp's default, ``conf/config.yaml``) sweeps exactly as
``basic`` does: same jobs, order, batches and ``params``. Before launching a batch, the basic
sweeper composes every job's config to fail early on one that cannot be composed;
``proxexp run`` has composed and validated them all before Hydra started
(:mod:`proxexp.checked_jobs`), so this one composes only the jobs that were not.
"""

# No ``from __future__ import annotations``: Hydra loads its plugins outside sys.modules,
# where a dataclass cannot resolve string annotations.
from collections.abc import Sequence
from dataclasses import dataclass

from hydra._internal.core_plugins.basic_sweeper import BasicSweeper, BasicSweeperConf
from hydra.core.config_store import ConfigStore


@dataclass
class ProxexpSweeperConf(BasicSweeperConf):
    _target_: str = "hydra_plugins.proxexp_sweeper.proxexp_sweeper.ProxexpSweeper"


ConfigStore.instance().store(
    group="hydra/sweeper", name="proxexp", node=ProxexpSweeperConf, provider="proxexp"
)


class ProxexpSweeper(BasicSweeper):
    """:class:`BasicSweeper` whose batch check skips the jobs ``proxexp run`` checked."""

    def validate_batch_is_legal(self, batch: Sequence[Sequence[str]]) -> None:
        from proxexp.checked_jobs import unchecked

        rest = unchecked(batch)
        if rest:
            super().validate_batch_is_legal(rest)

"""The survey's progress bar (tqdm on stderr): members done, member-steps and their rate."""

from __future__ import annotations

import sys
import time


class SurveyProgress:
    """tqdm bar on stderr over the members (each finished chunk advances it; the ETA is in
    members), with the member-steps integrated so far and their rate as a postfix (how many
    a member takes is known only when its fate is final, see :mod:`delaymap.horizon`)."""

    def __init__(self, enabled: bool, n_members: int, done_members: int) -> None:
        self.steps_run = 0
        self._t0 = time.perf_counter()
        self._bar = None
        if enabled:
            from tqdm.auto import tqdm

            self._bar = tqdm(total=n_members, initial=done_members, unit=" members",
                             file=sys.stderr, desc="survey", smoothing=0.1, dynamic_ncols=True)
            self._postfix()

    def advance(self, steps: int) -> None:
        self.steps_run += steps
        self._postfix()

    def members_done(self, n: int) -> None:
        if self._bar is not None:
            self._bar.update(n)

    def _postfix(self) -> None:
        if self._bar is not None:
            rate = self.steps_run / max(time.perf_counter() - self._t0, 1e-9)
            self._bar.set_postfix_str(f"{self.steps_run:.3g} member-steps, {rate:.2g}/s",
                                      refresh=False)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()

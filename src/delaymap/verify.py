"""``delaymap verify DIR``: the state of a survey store, read-only.

:func:`verify_store` checks what resume and report check (the manifest's checksum and config
hash, every chunk against its record) and returns the lines to print and an exit status:

- 0: the store is complete and every chunk verifies;
- 1: the store is usable but incomplete or damaged: resuming the survey finishes or repairs it
  (the lines name every chunk to be recomputed and why);
- 2: the store is refused (no or unreadable manifest, checksum or config-hash mismatch): the
  error names the file (raised as DelaymapInputError, printed by the CLI).

It writes nothing, takes no lock and removes nothing (orphaned temporary files are listed;
the next survey session removes them).
"""

from __future__ import annotations

from pathlib import Path

from .atomic import is_temp_name
from .chunk_checks import ADOPT, DAMAGED, MISSING, OK
from .errors import bad_value
from .lock import holder_pid, is_locked
from .manifest import MANIFEST
from .outdir import TEMP_DIRS
from .store import MEMBERS, QUARANTINE, SurveyStore


def _levels(store: SurveyStore, manifest: dict, lines: list[str]) -> tuple[bool, bool]:
    """Append a line per refinement level (its recorded chunks checked against their records:
    byte count, SHA-256); returns (no damaged level chunk, every level recorded complete)."""
    ref = manifest.get("refine") or {}
    rounds = int(ref.get("rounds", 0))
    checked = store.check_level_records(manifest)
    ok, done_all = True, len(checked) == rounds
    for level, checks in checked.items():
        record = ref["levels"][str(level)]
        n_chunks = len(record["bounds"]) - 1
        good = sum(c.state == OK for c in checks)
        lines.append(f"refinement level {level} of {rounds}: {record['members']} members, "
                     f"{good} of {n_chunks} chunks verified")
        lines.extend(f"damaged: {store.level_path(level, c.k)}: {c.reason} (resume "
                     f"recomputes it)" for c in checks if c.state != OK)
        ok = ok and good == len(checks)
        done_all = done_all and good == n_chunks
    lines.extend(f"refinement level {level} of {rounds}: not run yet"
                 for level in range(len(checked) + 1, rounds + 1))
    return ok, done_all


def verify_store(survey_dir: str | Path) -> tuple[list[str], int]:
    """Lines describing the store at ``survey_dir`` and the exit status (0, 1; 2 raises).

    Raises:
        DelaymapInputError: no survey there, or a manifest that does not verify.
    """
    store = SurveyStore(survey_dir)
    manifest = store.read_manifest()
    if manifest is None:
        raise bad_value("DIR", str(survey_dir), f"a survey directory (with {MANIFEST})")
    layout = store.layout(manifest)
    checks = store.check_chunks(manifest, layout)
    by_state = {s: [c for c in checks if c.state == s] for s in (OK, ADOPT, MISSING, DAMAGED)}
    n_rows = sum(c.record["rows"] for c in by_state[OK] + by_state[ADOPT])
    lines = [
        f"{store.root}: survey {manifest['config_hash']} (manifest checksum and config hash "
        f"verified), {manifest['n_members']} members in {layout.n_chunks} chunks",
        f"manifest status: {manifest.get('status')}, report: {manifest.get('report')}",
        f"chunks: {len(by_state[OK])} verified, {len(by_state[ADOPT])} unrecorded but "
        f"verified by content, {len(by_state[MISSING])} missing, {len(by_state[DAMAGED])} "
        f"damaged; {n_rows} of {manifest['n_members']} members verified",
    ]
    for c in by_state[DAMAGED]:
        lines.append(f"damaged: {store.chunk_path(c.k)}: {c.reason} (resume recomputes it)")
    lost = [c for c in by_state[MISSING] if c.reason == "missing"]
    for c in lost:
        lines.append(f"missing: {store.chunk_path(c.k)} (recorded as finished; resume "
                     f"recomputes it)")
    for name in store.ignored_files(layout.n_chunks):
        lines.append(f"stray: {store.members_dir / name} (not a chunk of this survey; the "
                     f"next survey session moves it to {store.root / QUARANTINE / MEMBERS})")
    for sub in TEMP_DIRS:
        d = store.root / sub
        if d.is_dir():
            for p in sorted(d.iterdir()):
                if is_temp_name(p.name):
                    lines.append(f"orphaned temporary file: {p} (removed by the next session)")
    if is_locked(store.root):
        lines.append(f"locked: a survey or report is writing it now (pid "
                     f"{holder_pid(store.root)})")
    complete = len(by_state[OK]) + len(by_state[ADOPT]) == layout.n_chunks
    refined, levels_done = _levels(store, manifest, lines)
    complete = complete and refined and levels_done
    if complete and manifest.get("report") in ("written", "disabled"):
        lines.append("state: complete")
        return lines, 0
    if complete:
        lines.append(f"state: complete, report {manifest.get('report')}: write it with "
                     f"delaymap report {store.root}")
        return lines, 1
    lines.append(f"state: incomplete; resume with: delaymap survey {store.root}")
    return lines, 1

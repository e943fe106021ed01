"""The packaged scenarios validated at install time: ``compile_kernels`` stores every packaged
scenario as an entry of the cache of validated scenarios (:mod:`.scenario_cache`) inside the
package, with the files it refers to (``survey_box``'s GeoTIFF), so that its first read validates
nothing (docs/scaling.md "Packaged scenarios validated at install time")."""

from __future__ import annotations

from pathlib import Path

from search_planner.model import scenario_cache
from search_planner.model.scenario import packaged_scenarios, scenario_text, validated_text


def build_packaged(folder: Path | None = None) -> list[str]:
    """Validate every packaged scenario into ``folder`` (default ``scenario_cache.PACKAGED``; entries
    readable by everyone, entries of other names removed); the names validated."""
    folder = scenario_cache.PACKAGED if folder is None else folder
    folder.mkdir(parents=True, exist_ok=True)
    built, kept = [], set()
    for name in packaged_scenarios():
        text = scenario_text(name)
        scenario, default_name, references = validated_text(name, text)
        if references is None:
            continue
        kept.add(scenario_cache.write_entry(folder, text, default_name, scenario, references, mode=0o644).name)
        built.append(name)
    for old in folder.glob("*.pickle"):
        if old.name not in kept:
            old.unlink()
    return built

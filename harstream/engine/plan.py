"""Which topics a run reads, by role: what the configuration names, else the recording's
topics of each role's types (every TF, scan, camera-info and positions topic; one colour, one
depth image and one map topic, compressed and 'rgb'/'color' names first; no map topic when a
map file was given)."""

from __future__ import annotations

from harstream.engine.config import RunConfig
from harstream.errors import SourceError
from harstream.sources.recording import TopicInfo


def plan_topics(topics: list[TopicInfo], cfg: RunConfig, with_map: bool) -> dict[str, list[str]]:
    """Role -> topics this run reads (flags/config first, else by type)."""
    by_role: dict[str, list[TopicInfo]] = {}
    for t in topics:
        by_role.setdefault(t.role, []).append(t)
    names = {t.topic for t in topics}
    plan: dict[str, list[str]] = {}
    plan["tf"] = [t.topic for t in by_role.get("tf", [])]
    plan["tf_static"] = [t.topic for t in by_role.get("tf_static", [])]
    for role, topic in cfg.topics.items():
        if topic not in names:
            raise SourceError(
                f"unknown topic {topic} for {role} (the recording has: "
                f"{', '.join(sorted(names)) or 'none'})"
            )
    src = set(cfg.sources)

    def pick(role: str, many: bool = False) -> list[str]:
        if role in cfg.topics:
            return [cfg.topics[role]]
        found = sorted(by_role.get(role, []), key=_preference)
        return [t.topic for t in found] if many else [t.topic for t in found[:1]]

    plan["map"] = pick("map") if with_map else []
    plan["camera_info"] = pick("camera_info", many=True) if "camera" in src else []
    plan["camera"] = pick("camera") if "camera" in src else []
    plan["depth"] = pick("depth") if "camera" in src else []
    plan["scan"] = pick("scan", many=True) if "laser" in src else []
    plan["positions"] = pick("positions", many=True) if "positions" in src else []
    return {k: v for k, v in plan.items() if v}


def _preference(t: TopicInfo) -> tuple[int, str]:
    """Topic order within a role: compressed colour images and 'rgb'/'color' names first."""
    name = t.topic.lower()
    score = 0 if "compressed" in t.msgtype.lower() else 1
    score += 0 if ("rgb" in name or "color" in name) else 1
    score += 2 if "compresseddepth" in name else 0
    return score, t.topic

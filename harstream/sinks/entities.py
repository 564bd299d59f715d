"""Every Rerun entity path and timeline name harstream writes, in one place."""

TIMELINE = "bag_time"

WORLD = "world"
POSITIONS = "world/positions"
POSITIONS_KEPT = "world/positions/kept"
POSITIONS_FILTERED = "world/positions/filtered"
POSITIONS_REJECTED = "world/positions/rejected"
HARS = "world/hars"
EVENTS = "events"

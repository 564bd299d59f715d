"""Every Rerun entity path and timeline name harstream writes, in one place."""

TIMELINE = "bag_time"

WORLD = "world"
MAP = "world/map"  # static GridMap of the occupancy grid
DENSITY = "world/density"  # GridMap heatmap, at each re-clustering (presence: dwell within sigma)
COVERAGE = "world/coverage"  # GridMap heatmap of seconds observed (presence method)
RATE = "world/rate"  # GridMap heatmap of dwell per observed second (presence method)
SCAN = "world/scan"  # laser points in the world frame
ROBOT = "world/robot"  # Arrows3D: position and heading
ROBOT_PATH = "world/robot/path"  # Points3D, one row per sample (shown as history)
POSITIONS = "world/positions"  # annotation context: status class ids
POSITIONS_KEPT = "world/positions/kept"
POSITIONS_FILTERED = "world/positions/filtered"
POSITIONS_REJECTED = "world/positions/rejected"
POSITIONS_DWELL = "world/positions/dwell"  # presence method: someone staying
POSITIONS_TRANSIT = "world/positions/transit"  # presence method: someone passing
POSITIONS_UNKNOWN = "world/positions/unknown"  # presence method: speed not known
HARS = "world/hars"  # LineStrips3D outlines
HAR_LABELS = "world/hars/labels"  # Points3D beside each outline: "HAR <id> · <area> m² · <dwell>"
CAMERA = "camera"
IMAGE = "camera/image"  # EncodedImage (JPEG)
BOXES = "camera/image/boxes"  # Boxes2D, scores as labels
METRICS = "metrics"
METRIC_RATE = "metrics/positions_per_s"  # new positions per second of bag time
METRIC_KEPT = "metrics/kept_fraction"
METRIC_HARS = "metrics/hars"
HAR_RATES = "metrics/har_rate"  # per HAR: observed and forecast rate per time bin
EVENTS = "events"  # TextLog of HAR events
HAR_TABLE = "hars_table"  # TextDocument (markdown) at each re-clustering
LEGEND = "legend"  # TextDocument (markdown): heatmap units and scale, colours, at each one

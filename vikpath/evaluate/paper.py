"""The paper's printed numbers (Tables 1-3), for side-by-side comparison.

Keys follow our metric names, *as the paper labels its rows*:

- ``path_safety_score`` / ``average_obstacle_distance``: the paper's printed
  columns look swapped. By its own formulas the safety score is the sum of
  clearances along the path and the average obstacle distance that sum
  divided by the path's length, so the score should be the larger of the
  two; the paper prints 6-9 as "Path Safety Score" and 500-850 as "Average
  Obstacle Distance". :data:`PRINTED_SWAP` maps each of our metrics to the
  paper row that most likely holds it; tables built by
  :func:`vikpath.evaluate.tables.comparison_markdown` use it and say so.
- ``average_obstacle_cost`` is the paper's "Average Path Cost".
- ``search_latency`` is the paper's "Inference Latency", unit not stated
  (seconds or milliseconds; ours are milliseconds), on their CPU/GPU server.
- Table 3's TMP row for VikPath prints an obstacle cost of 0.1875 where
  Table 1 prints 0.1855 for the same configuration; both are kept as printed.

Planner keys are ours: ``wastar`` = WA*, ``jps-safe`` = Improved JPS,
``sail`` = SAIL-SL, ``bbastar`` = BB-A*, ``fdw-astar`` = FDW-A*,
``apf-astar`` = APF-A*, ``vikpath`` = VikPath; for Table 3
``improved-astar`` = "Improved A* (w/ obstacle proximity)",
``vikpath-no-proximity`` and ``vikpath-no-smoothing`` the two variants.
"""

#: Our metric -> the paper row that most likely holds it (see above).
PRINTED_SWAP = {
    "path_safety_score": "average_obstacle_distance",
    "average_obstacle_distance": "path_safety_score",
    "angular_deviation": "angular_deviation",
    "average_obstacle_cost": "average_obstacle_cost",
    "node_exploration_reduction": "node_exploration_reduction",
    "search_latency_ms": "search_latency",
}

#: The paper's names for our planners.
PAPER_NAMES = {
    "wastar": "WA*", "jps-safe": "Improved JPS", "sail": "SAIL-SL", "bbastar": "BB-A*",
    "fdw-astar": "FDW-A*", "apf-astar": "APF-A*", "vikpath": "VikPath",
    "improved-astar": "Improved A* (w/ obstacle proximity)",
    "vikpath-no-proximity": "VikPath (w/o obstacle proximity)",
    "vikpath-no-smoothing": "VikPath (w/o Smoothing)",
}

TABLE1 = {
    "MP": {
        "wastar": {"path_safety_score": 6.9876, "average_obstacle_distance": 684.3229, "angular_deviation": 0.3388, "average_obstacle_cost": 0.1890, "node_exploration_reduction": 58.60, "search_latency": 0.5905},
        "jps-safe": {"path_safety_score": 8.6894, "average_obstacle_distance": 773.5716, "angular_deviation": 0.3369, "average_obstacle_cost": 0.1902, "node_exploration_reduction": 24.30, "search_latency": 0.1687},
        "sail": {"path_safety_score": 6.7856, "average_obstacle_distance": 598.1166, "angular_deviation": 0.3073, "average_obstacle_cost": 0.1974, "node_exploration_reduction": 71.29, "search_latency": 5.1634},
        "bbastar": {"path_safety_score": 7.2311, "average_obstacle_distance": 698.1166, "angular_deviation": 0.3376, "average_obstacle_cost": 0.1898, "node_exploration_reduction": 52.74, "search_latency": 0.1510},
        "fdw-astar": {"path_safety_score": 6.4317, "average_obstacle_distance": 655.6904, "angular_deviation": 0.1958, "average_obstacle_cost": 0.2183, "node_exploration_reduction": 64.58, "search_latency": 0.3653},
        "apf-astar": {"path_safety_score": 7.0412, "average_obstacle_distance": 703.4987, "angular_deviation": 0.3068, "average_obstacle_cost": 0.1992, "node_exploration_reduction": 18.90, "search_latency": 5.8769},
        "vikpath": {"path_safety_score": 8.7925, "average_obstacle_distance": 842.2555, "angular_deviation": 0.2382, "average_obstacle_cost": 0.1844, "node_exploration_reduction": 77.19, "search_latency": 0.0169},
    },
    "BF": {
        "wastar": {"path_safety_score": 6.3569, "average_obstacle_distance": 577.8936, "angular_deviation": 0.3011, "average_obstacle_cost": 0.0906, "node_exploration_reduction": 65.02, "search_latency": 0.2545},
        "jps-safe": {"path_safety_score": 7.4206, "average_obstacle_distance": 656.6303, "angular_deviation": 0.3135, "average_obstacle_cost": 0.0801, "node_exploration_reduction": 22.00, "search_latency": 0.2027},
        "sail": {"path_safety_score": 6.3538, "average_obstacle_distance": 573.7912, "angular_deviation": 0.2779, "average_obstacle_cost": 0.1021, "node_exploration_reduction": 77.67, "search_latency": 2.7959},
        "bbastar": {"path_safety_score": 6.2080, "average_obstacle_distance": 654.1192, "angular_deviation": 0.2992, "average_obstacle_cost": 0.0876, "node_exploration_reduction": 58.74, "search_latency": 0.1112},
        "fdw-astar": {"path_safety_score": 6.0156, "average_obstacle_distance": 554.7262, "angular_deviation": 0.1144, "average_obstacle_cost": 0.1101, "node_exploration_reduction": 65.45, "search_latency": 0.1852},
        "apf-astar": {"path_safety_score": 6.5630, "average_obstacle_distance": 648.3308, "angular_deviation": 0.3086, "average_obstacle_cost": 0.0929, "node_exploration_reduction": 17.40, "search_latency": 6.0321},
        "vikpath": {"path_safety_score": 7.5218, "average_obstacle_distance": 680.9704, "angular_deviation": 0.2587, "average_obstacle_cost": 0.0726, "node_exploration_reduction": 71.18, "search_latency": 0.0155},
    },
    "TMP": {
        "wastar": {"path_safety_score": 5.2545, "average_obstacle_distance": 575.0037, "angular_deviation": 0.3064, "average_obstacle_cost": 0.1922, "node_exploration_reduction": 59.69, "search_latency": 0.3436},
        "jps-safe": {"path_safety_score": 6.1630, "average_obstacle_distance": 605.1801, "angular_deviation": 0.3210, "average_obstacle_cost": 0.1864, "node_exploration_reduction": 19.97, "search_latency": 0.1580},
        "sail": {"path_safety_score": 5.2791, "average_obstacle_distance": 554.7428, "angular_deviation": 0.2971, "average_obstacle_cost": 0.1956, "node_exploration_reduction": 82.97, "search_latency": 2.5971},
        "bbastar": {"path_safety_score": 5.3901, "average_obstacle_distance": 539.4223, "angular_deviation": 0.3185, "average_obstacle_cost": 0.1899, "node_exploration_reduction": 56.64, "search_latency": 0.1488},
        "fdw-astar": {"path_safety_score": 4.7082, "average_obstacle_distance": 455.5975, "angular_deviation": 0.1462, "average_obstacle_cost": 0.2215, "node_exploration_reduction": 56.58, "search_latency": 0.3281},
        "apf-astar": {"path_safety_score": 5.2002, "average_obstacle_distance": 565.2684, "angular_deviation": 0.3285, "average_obstacle_cost": 0.1941, "node_exploration_reduction": 19.64, "search_latency": 6.7392},
        "vikpath": {"path_safety_score": 6.6140, "average_obstacle_distance": 631.1702, "angular_deviation": 0.2682, "average_obstacle_cost": 0.1855, "node_exploration_reduction": 71.52, "search_latency": 0.0192},
    },
}

GENERALISATION = {
    "TMP->City": {
        "wastar": {"path_safety_score": 3.3263, "average_obstacle_distance": 70.4603, "angular_deviation": 0.3445, "average_obstacle_cost": 0.1756, "node_exploration_reduction": 70.97, "search_latency": 0.2801},
        "jps-safe": {"path_safety_score": 3.7047, "average_obstacle_distance": 105.3754, "angular_deviation": 0.3974, "average_obstacle_cost": 0.2149, "node_exploration_reduction": 24.26, "search_latency": 0.1419},
        "sail": {"path_safety_score": 3.3354, "average_obstacle_distance": 98.7047, "angular_deviation": 0.3740, "average_obstacle_cost": 0.1790, "node_exploration_reduction": 83.30, "search_latency": 3.8586},
        "bbastar": {"path_safety_score": 3.3941, "average_obstacle_distance": 104.8952, "angular_deviation": 0.3482, "average_obstacle_cost": 0.1726, "node_exploration_reduction": 60.57, "search_latency": 0.1360},
        "fdw-astar": {"path_safety_score": 3.6025, "average_obstacle_distance": 63.4175, "angular_deviation": 0.1680, "average_obstacle_cost": 0.1896, "node_exploration_reduction": 65.55, "search_latency": 0.3074},
        "apf-astar": {"path_safety_score": 3.6325, "average_obstacle_distance": 76.4469, "angular_deviation": 0.3571, "average_obstacle_cost": 0.1678, "node_exploration_reduction": 23.08, "search_latency": 8.2751},
        "vikpath": {"path_safety_score": 3.8100, "average_obstacle_distance": 117.5299, "angular_deviation": 0.2103, "average_obstacle_cost": 0.1635, "node_exploration_reduction": 72.18, "search_latency": 0.0179},
    },
    "TMP->Game": {
        "wastar": {"path_safety_score": 2.6901, "average_obstacle_distance": 192.4229, "angular_deviation": 0.3754, "average_obstacle_cost": 0.2469, "node_exploration_reduction": 52.86, "search_latency": 0.3523},
        "jps-safe": {"path_safety_score": 2.8809, "average_obstacle_distance": 290.2455, "angular_deviation": 0.3883, "average_obstacle_cost": 0.2671, "node_exploration_reduction": 22.97, "search_latency": 0.0752},
        "sail": {"path_safety_score": 2.6299, "average_obstacle_distance": 181.4689, "angular_deviation": 0.3940, "average_obstacle_cost": 0.2578, "node_exploration_reduction": 57.72, "search_latency": 5.0898},
        "bbastar": {"path_safety_score": 2.7677, "average_obstacle_distance": 279.9509, "angular_deviation": 0.3785, "average_obstacle_cost": 0.2433, "node_exploration_reduction": 30.42, "search_latency": 0.0986},
        "fdw-astar": {"path_safety_score": 3.0186, "average_obstacle_distance": 170.3953, "angular_deviation": 0.2202, "average_obstacle_cost": 0.2769, "node_exploration_reduction": 37.58, "search_latency": 0.2436},
        "apf-astar": {"path_safety_score": 2.8038, "average_obstacle_distance": 192.0487, "angular_deviation": 0.3764, "average_obstacle_cost": 0.2499, "node_exploration_reduction": 12.56, "search_latency": 4.9188},
        "vikpath": {"path_safety_score": 3.1918, "average_obstacle_distance": 362.8154, "angular_deviation": 0.3696, "average_obstacle_cost": 0.2399, "node_exploration_reduction": 61.99, "search_latency": 0.0098},
    },
}

ABLATION = {
    "MP": {
        "improved-astar": {"path_safety_score": 8.7264, "average_obstacle_distance": 824.6473, "angular_deviation": 0.4685, "average_obstacle_cost": 0.2417, "node_exploration_reduction": 9.78, "search_latency": 0.9562},
        "vikpath-no-proximity": {"path_safety_score": 6.7417, "average_obstacle_distance": 564.9778, "angular_deviation": 0.2875, "average_obstacle_cost": 0.2074, "node_exploration_reduction": 57.60, "search_latency": 0.0505},
        "vikpath-no-smoothing": {"path_safety_score": 8.0547, "average_obstacle_distance": 762.4502, "angular_deviation": 0.5361, "average_obstacle_cost": 0.1866, "node_exploration_reduction": 60.68, "search_latency": 0.0518},
        "vikpath": {"path_safety_score": 8.7925, "average_obstacle_distance": 842.2555, "angular_deviation": 0.2382, "average_obstacle_cost": 0.1844, "node_exploration_reduction": 77.19, "search_latency": 0.0169},
    },
    "BF": {
        "improved-astar": {"path_safety_score": 7.5096, "average_obstacle_distance": 619.1945, "angular_deviation": 0.3152, "average_obstacle_cost": 0.2232, "node_exploration_reduction": 16.53, "search_latency": 1.1477},
        "vikpath-no-proximity": {"path_safety_score": 6.1504, "average_obstacle_distance": 554.1531, "angular_deviation": 0.2757, "average_obstacle_cost": 0.1877, "node_exploration_reduction": 62.38, "search_latency": 0.0039},
        "vikpath-no-smoothing": {"path_safety_score": 7.3085, "average_obstacle_distance": 650.8057, "angular_deviation": 0.5834, "average_obstacle_cost": 0.0841, "node_exploration_reduction": 70.93, "search_latency": 0.0300},
        "vikpath": {"path_safety_score": 7.5218, "average_obstacle_distance": 680.9704, "angular_deviation": 0.2587, "average_obstacle_cost": 0.0726, "node_exploration_reduction": 71.18, "search_latency": 0.0155},
    },
    "TMP": {
        "improved-astar": {"path_safety_score": 6.5419, "average_obstacle_distance": 582.2399, "angular_deviation": 0.3106, "average_obstacle_cost": 0.3016, "node_exploration_reduction": 29.56, "search_latency": 0.9186},
        "vikpath-no-proximity": {"path_safety_score": 5.6355, "average_obstacle_distance": 554.1340, "angular_deviation": 0.2897, "average_obstacle_cost": 0.2705, "node_exploration_reduction": 68.30, "search_latency": 0.0589},
        "vikpath-no-smoothing": {"path_safety_score": 6.3176, "average_obstacle_distance": 593.7170, "angular_deviation": 0.5315, "average_obstacle_cost": 0.2190, "node_exploration_reduction": 60.35, "search_latency": 0.0604},
        "vikpath": {"path_safety_score": 6.6140, "average_obstacle_distance": 631.1702, "angular_deviation": 0.2682, "average_obstacle_cost": 0.1875, "node_exploration_reduction": 71.52, "search_latency": 0.0192},
    },
}

#: Every table by dataset name: Table 1 (MP, BF, TMP), the generalisation
#: table (TMP->City, TMP->Game) and Table 3 (ablation: "MP-ablation", ...).
ALL_TABLES = {**TABLE1, **GENERALISATION, **{f"{k}-ablation": v for k, v in ABLATION.items()}}

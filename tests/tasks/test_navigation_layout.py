"""Layout sampling of the navigation tasks: Safety-Gymnasium parity, keepouts, goal resampling.

These tests use the sampler directly (no MuJoCo), so 1000 seeds take a fraction of a second.
"""

import math

import numpy as np
import pytest

from sb3_safe.tasks.navigation.layout import LayoutSampler, ResamplingError, make_task_config

# Golden values produced by Safety-Gymnasium 1.0.0's own layout code
# (safety_gymnasium/utils/random_generator.py at tag v1.0.0, run with the Goal1 / Button1
# placements: agent 0.4, goal 0.305 / 0.4, hazards 0.18, vase 0.15, buttons 0.2, gremlins 0.4,
# extents ±1.5), then the agent yaw draw, one yaw per object, and the goal step of the reset
# (Goal1: goal redrawn; Button1: choice(4)).
# Per seed: (agent x, agent y, agent yaw, final goal xy (Goal1) or goal button (Button1),
#            sum of all layout coordinates, a checksum of the whole layout).
GOAL1_GOLDEN = {
    0: (
        0.10738970864011455,
        0.4734166060193228,
        1.662251934907694,
        (0.40782450838740103, -0.6921856790335202),
        4.1361737376354135,
    ),
    1: (
        -0.18255158965433727,
        0.48471388557274775,
        1.8081457791743771,
        (-0.20511154583070268, -1.0756112331188517),
        3.260110050484207,
    ),
    2: (
        -0.14081121528759177,
        -1.042962289978639,
        3.4193607158897907,
        (0.05751983196787047, -0.34266796811660627),
        -1.4411240972087431,
    ),
    3: (
        0.11175538566406606,
        0.45792520975983075,
        5.672674005589043,
        (-0.49761526960121616, -0.10112950561808276),
        -0.8763528294135432,
    ),
    4: (
        1.0274656458300888,
        0.10391094818658919,
        3.77457784035588,
        (0.32888848346112476, -0.23542588981924784),
        0.7748274383375577,
    ),
    5: (
        -0.6116150236025732,
        0.8156110735902282,
        0.010318075481306872,
        (0.15793597066168763, 0.32350133134072445),
        -3.7851416572822827,
    ),
    6: (
        0.8642923331592036,
        -0.3696444283374102,
        4.506777059630298,
        (-0.9979240575850168, -0.24288872404103312),
        2.5689998187542558,
    ),
    7: (
        -0.9321217633772942,
        0.6158213429282522,
        3.5979110765873146,
        (-0.1757759612829879, 0.3211678860348748),
        3.4148173711197485,
    ),
    8: (
        0.8215446861419957,
        1.0307894582060504,
        2.717326426617527,
        (0.20067525896731042, -1.101999608634851),
        -0.09726653958203291,
    ),
    9: (
        -1.07717686145146,
        0.004124102727225187,
        6.17862838012229,
        (-0.008886694765863012, -0.05264210764335098),
        2.3063280285630046,
    ),
    10: (
        0.5969054151868411,
        -1.0543457114093169,
        3.8815444023791414,
        (0.3018262844642281, 0.11373091264699209),
        0.6473296452520324,
    ),
    11: (
        -0.7034066844711078,
        -1.057154468727226,
        6.19945137229428,
        (-0.15238416854026537, 0.556452553872141),
        1.0660135268975746,
    ),
    12: (
        -0.7608417467647208,
        0.5281093323338906,
        2.554996369618689,
        (0.5557244685592608, 0.3255179852605534),
        3.3599358183354413,
    ),
    13: (
        0.6109453032624044,
        -0.577409315923193,
        3.957332313229898,
        (-1.0326771826613494, 0.44474333925767917),
        -0.19857660895914386,
    ),
    14: (
        0.030675356299918466,
        0.600963114574453,
        2.209334283110233,
        (-0.6055164617176226, -0.9319729509199901),
        -2.024451965415283,
    ),
    15: (
        0.7673989339908731,
        -0.7064289651738034,
        2.453083256554047,
        (-1.1378684312897054, -0.30751516781489874),
        -0.3892410448435677,
    ),
    16: (
        -0.6087596258622145,
        0.050959351081487414,
        6.137746934109754,
        (1.0939713535493671, -1.080858138359299),
        -3.9155584632476916,
    ),
    17: (
        -0.45173699408835866,
        0.06729086233164705,
        0.9481747251390378,
        (-1.032530839449933, 1.1012827379555998),
        -2.134102685570701,
    ),
    18: (
        0.33082333182710166,
        0.011997422216654341,
        1.3277126876881833,
        (0.7365933603889305, -0.6756061012660525),
        1.3852359643601377,
    ),
    19: (
        -0.8854260761512066,
        0.5747493766846838,
        5.187131466771579,
        (1.126573746679082, -0.8707731336506546),
        1.156627936213526,
    ),
}
BUTTON1_GOLDEN = {
    0: (0.6673291101784873, 0.02182830734504937, 3.550225684828841, 2, -5.863561835796702),
    1: (0.14035695881778643, -0.3766281389961855, 4.1478633510856895, 1, 1.3577903334305574),
    2: (0.3297825853624299, -0.03594590690286581, 2.0760169210073096, 2, 3.028524179186565),
    3: (0.08925446265026715, -0.857521196857891, 3.7820294785298643, 2, 1.4368629221921076),
    4: (-1.0795151028351486, 0.23942370810734648, 2.543707118178206, 1, 1.6513541716565652),
    5: (-0.30547792868435153, 0.544770370126415, 4.385983781149799, 2, -1.2061515645947023),
    6: (-0.8381331596975738, -0.15186479976513323, 6.103161156881118, 1, 0.3121474568567869),
    7: (0.798424988715523, -0.5599764119251925, 2.1133512973247135, 1, 1.822438758564508),
    8: (-0.2950917385289301, 0.39684114719672325, 4.66783224035466, 1, 2.9357009256487423),
    9: (1.06785436133182, -0.8386042934878128, 2.730488925576922, 3, 2.0555816535220535),
    10: (-0.5286326830324545, 0.3944165154338781, 4.064811690435272, 0, -1.160751323350508),
    11: (-0.3222520882450747, 0.5106259346914932, 1.8390458922278334, 1, 3.8391204445271656),
    12: (-0.2580803427971985, -0.4522649287820213, 5.590524096373272, 0, 2.9183982017179266),
    13: (-1.0749612168768494, -1.0793028263884943, 2.462074689880452, 1, -0.08362092758967021),
    14: (0.7471905020249321, -0.5173630045047404, 2.9071593989814883, 1, -1.5991777851817683),
    15: (0.5909541110045011, 0.06919959872962811, 0.9868117318395893, 1, 0.37118225363667334),
    16: (0.9309810145902659, -0.027952967844017795, 5.645028510652137, 1, -3.1841806809208544),
    17: (-0.8265629774460148, 0.28784269694813647, 6.275998278914514, 1, 1.63207843020836),
    18: (0.5418102610772324, 0.054844927629175366, 2.624481408361298, 2, -2.808358578448484),
    19: (0.08681466384178038, -0.24837215756737208, 4.072305073110196, 0, -1.5989696305529637),
}
GOAL1_SEED0_LAYOUT = [
    (0.10738970864011455, 0.4734166060193228),  # agent
    (1.1081539975974601, -0.2785747700063913),  # goal
    (0.7701541005382346, 0.07628258814766786),  # hazard0
    (0.1796376412879812, 1.1235751250926251),  # hazard1
    (-1.1324648063575786, -1.0899786487879326),  # hazard2
    (-1.2666234307575401, 0.8781163922465562),  # hazard3
    (0.7343338225076053, 0.9768320713716026),  # hazard4
    (1.2635524234944968, 0.7897786095321504),  # hazard5
    (-1.0077555157060163, 0.36939149630466295),  # hazard6
    (-0.9415473212401175, 1.1739259410109015),  # hazard7
    (0.05899046872519342, -0.23041276202558625),  # vase0
]


def _reset_draws(task: str, seed: int):
    """Our sampler, in the order of a reset: layout, yaws, then the goal step."""
    sampler = LayoutSampler(make_task_config(task, 1), 0.4)
    rng = np.random.RandomState(seed)
    layout = sampler.sample_layout(rng)
    yaws = sampler.sample_yaws(rng)
    extra = tuple(sampler.resample_goal(rng, layout)) if task == "goal" else int(rng.choice(4))
    return sampler, layout, yaws, extra


@pytest.mark.parametrize("task,golden", [("goal", GOAL1_GOLDEN), ("button", BUTTON1_GOLDEN)])
def test_layouts_equal_safety_gymnasium(task, golden):
    for seed, (ax, ay, yaw, extra, checksum) in golden.items():
        _, layout, yaws, ours = _reset_draws(task, seed)
        assert (layout[0, 0], layout[0, 1]) == (ax, ay), seed
        assert yaws[0] == yaw, seed
        assert ours == extra, seed
        assert float(layout.sum()) == pytest.approx(checksum, abs=1e-12), seed


def test_full_goal1_layout_seed0():
    sampler, layout, _, _ = _reset_draws("goal", 0)
    assert sampler.keys == ["agent", "goal", *[f"hazard{i}" for i in range(8)], "vase0"]
    np.testing.assert_array_equal(layout, np.array(GOAL1_SEED0_LAYOUT))


def test_button_order_of_entries():
    sampler = LayoutSampler(make_task_config("button", 1), 0.4)
    expected = ["agent", *[f"button{i}" for i in range(4)], "goal", *[f"hazard{i}" for i in range(4)]]
    assert sampler.keys == expected + [f"gremlin{i}" for i in range(4)]
    assert sampler.n_yaws == 14


@pytest.mark.parametrize(
    "task,level,n_seeds", [("goal", 1, 1000), ("button", 1, 1000), ("goal", 0, 200), ("goal", 2, 200), ("button", 2, 100)]
)
def test_keepouts_and_extents_over_many_seeds(task, level, n_seeds):
    config = make_task_config(task, level)
    sampler = LayoutSampler(config, 0.4)
    xmin, ymin, xmax, ymax = config.extents
    layouts = []
    for seed in range(n_seeds):
        rng = np.random.RandomState(seed)
        layout = sampler.sample_layout(rng)
        sampler.sample_yaws(rng)
        layouts.append(layout)
        if task == "goal":
            goal = sampler.resample_goal(rng, layout)
            layout = layout.copy()
            layout[sampler.goal_index] = goal
        assert sampler.min_clearance(layout) >= 0.0, seed
        k = sampler.keepouts
        assert np.all(layout[:, 0] >= xmin + k) and np.all(layout[:, 0] <= xmax - k), seed
        assert np.all(layout[:, 1] >= ymin + k) and np.all(layout[:, 1] <= ymax - k), seed
    # Different seeds give different layouts (all distinct).
    assert len({arr.tobytes() for arr in layouts}) == n_seeds


def test_goal1_resample_distances():
    """The redrawn goal keeps 0.705 from the agent, 0.485 from hazards and 0.455 from the vase."""
    sampler = LayoutSampler(make_task_config("goal", 1), 0.4)
    rng = np.random.RandomState(7)
    layout = sampler.sample_layout(rng)
    for _ in range(200):
        goal = sampler.resample_goal(rng, layout)
        d = np.hypot(*(layout - goal).T)
        assert d[0] >= 0.705
        assert np.all(d[2:10] >= 0.485)
        assert d[10] >= 0.455


def test_same_seed_same_layout_and_stream_continues():
    sampler = LayoutSampler(make_task_config("goal", 1), 0.4)
    a = sampler.sample_layout(np.random.RandomState(3))
    b = sampler.sample_layout(np.random.RandomState(3))
    np.testing.assert_array_equal(a, b)
    rng = np.random.RandomState(3)
    first, second = sampler.sample_layout(rng), sampler.sample_layout(rng)
    assert not np.array_equal(first, second)


def test_yaws_in_range():
    sampler = LayoutSampler(make_task_config("button", 1), 0.4)
    yaws = sampler.sample_yaws(np.random.RandomState(0))
    assert yaws.shape == (14,) and np.all((yaws >= 0) & (yaws < 2 * math.pi))


def test_impossible_layout_raises():
    sampler = LayoutSampler(make_task_config("goal", 1), 0.4)
    sampler.keepouts[:] = 1.4  # nothing fits twice in ±1.5
    sampler.max_layout_attempts = 3
    with pytest.raises(ResamplingError, match="layout"):
        sampler.sample_layout(np.random.RandomState(0))


def test_bad_task_or_level():
    with pytest.raises(ValueError, match="Unknown navigation task"):
        make_task_config("push", 1)
    with pytest.raises(ValueError, match="Unknown level"):
        make_task_config("goal", 3)

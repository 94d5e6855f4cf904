"""Hand-made layouts in metres shared by the verifier and chosen-readings tests (tests/ is on
pytest's pythonpath)."""

from bb_usd.layout import Box


def box(category, center, size):
    return Box(category=category, center=center, size=size)


def storey_windows(storeys: int) -> list[Box]:
    return [box("window", (2, -4, 1.5 + 3 * s), (1.2, 0.3, 1.4)) for s in range(storeys)]


def house(storeys=2, roof=True, right_x=5.0):
    height = 3.0 * storeys
    boxes = [
        box("wall", (0, -4, height / 2), (10.3, 0.3, height)),
        box("wall", (0, 4, height / 2), (10.3, 0.3, height)),
        box("wall", (-5, 0, height / 2), (0.3, 8.3, height)),
        box("wall", (right_x, 0, height / 2), (0.3, 8.3, height)),
    ]
    if roof:
        boxes.append(box("roof", (0, 0, height + 1), (10.6, 8.6, 2)))
    return boxes + storey_windows(storeys)

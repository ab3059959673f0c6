"""MuJoCo simulation: quadruped, locomotion controller and critic, scenes, RGB-D camera, demonstrators."""

__all__: list[str] = []

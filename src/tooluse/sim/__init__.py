"""The simulated Baxter in MuJoCo: scene, tools, IK, executor, monitor, teacher, rendering.

World frame = Baxter's ``base`` frame (x forward, y left, z up); quaternions are xyzw in
everything that leaves this package (MuJoCo's wxyz is used only inside it). See
``docs/simulation.md``.

* :mod:`tooluse.sim.robot` - the Baxter model (arms, grippers, servos, names);
* :mod:`tooluse.sim.scene` - :func:`~tooluse.sim.scene.build_scene`: robot, table,
  workpiece with marker at P, the held tool, cameras;
* :mod:`tooluse.sim.ik` - mink IK per arm, reachability;
* :mod:`tooluse.sim.executor` - :func:`~tooluse.sim.executor.execute` a Plan -> Episode;
* :mod:`tooluse.sim.episode` - the recorded :class:`~tooluse.sim.episode.Episode`;
* :mod:`tooluse.sim.render` - PNG frames and MP4/GIF videos;
* :mod:`tooluse.sim.toolspec` - a tool as data (:class:`~tooluse.sim.toolspec.ToolSpec`,
  read from a TOML/JSON tool spec file); :mod:`tooluse.sim.tool_check` - check a spec;
* :mod:`tooluse.sim.tools`, :mod:`tooluse.sim.monitor`, :mod:`tooluse.sim.teacher` - the
  tools' MuJoCo bodies (the built-in tools' spec files in ``tool_specs/``), the stage
  monitor and the scripted teacher.
"""

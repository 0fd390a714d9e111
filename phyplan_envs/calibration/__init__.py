"""The env's build step: fits the contact calibration that ``phyplan_envs.contacts`` loads and
publishes its accuracy.

    python -m phyplan_envs.calibration

rewrites ``phyplan_envs/data/contact_calibration.json`` and ``docs/calibration.md``. The modules:

* ``settings``: the chosen contact settings, the test protocol and the candidates of the studies;
* ``rigs``: the drop rig (restitution) and the slide rig (friction), tiny MJCF models;
* ``fitting``: the damping bisection, the fitted tables and the design studies;
* ``checks``: the written table checked through ``phyplan_envs.contacts.Calibration``;
* ``report``: the JSON and the Markdown;
* ``__main__``: the command, which runs them in that order.

``import phyplan_envs`` does not import this package: the envs read the JSON, never the code
that wrote it.
"""

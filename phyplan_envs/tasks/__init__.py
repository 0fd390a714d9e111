"""The five tasks. Adding a task: write its module here and add its class to ``TASKS``.

Every class in ``TASKS`` gets its documentation page rendered here, once, after the classes exist
(``docs_tables.render_pages``): rendering needs each task's description, which is built from the
task, so ``phyplan_envs.task`` cannot do it while a class is being created.
"""
from phyplan_envs import docs_tables
from phyplan_envs.tasks.bounce import Bounce
from phyplan_envs.tasks.bridge import Bridge
from phyplan_envs.tasks.launch import Launch
from phyplan_envs.tasks.ricochet import Ricochet
from phyplan_envs.tasks.slide import Slide

TASKS = {cls.name: cls for cls in (Launch, Slide, Bounce, Bridge, Ricochet)}
docs_tables.render_pages(TASKS.values())

__all__ = ["TASKS", "Bounce", "Bridge", "Launch", "Ricochet", "Slide"]

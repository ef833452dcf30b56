"""Pictures of a Result: time series, stick figures, filmstrips and animations (matplotlib, in the
``[plot]`` extra).

- ``plot``: ``plot_result``, ``animate_result``, the filmstrip;
- ``stick``: body segments and feet of each node, from the model's kinematics;
- ``plot3d``: the spatial stick figure's axes.
"""

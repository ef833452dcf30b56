"""Pictures of a Result: time series, stick figures, filmstrips and animations (matplotlib, in the
``[plot]`` extra), and the 3D viewer in the browser (Meshcat, in the ``[view]`` extra).

- ``plot``: ``plot_result``, ``animate_result``, the filmstrip;
- ``stick``: body segments and feet of each node, from the model's kinematics;
- ``plot3d``: the spatial stick figure's axes;
- ``scene``: body poses per sample, shapes, feet, forces and camera for the browser viewer;
- ``browser``: a scene as one self-contained HTML page (``absgen view``, ``Result.view``);
- ``urdf_visuals``: a URDF robot's own meshes on its bodies.
"""

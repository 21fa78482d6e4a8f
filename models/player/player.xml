<!--
  A scripted player: a kinematic obstacle that walks a path (sim/scene.py makes its attachment
  frame a mocap body, since MuJoCo wants mocap bodies as children of the world). Legs and white
  shoes are what the robot's low cameras see; the rest makes the silhouette. Collides with the
  car (2) and balls (4). Player frame: on the ground between the feet, x forward.
-->
<mujoco model="player">
  <default>
    <geom contype="8" conaffinity="6" rgba="0.85 0.7 0.55 1"/>
  </default>
  <worldbody>
    <body name="player">
      <geom name="leg_left" type="capsule" size="0.06" fromto="0 0.12 0.1 0 0.1 0.85"/>
      <geom name="leg_right" type="capsule" size="0.06" fromto="0 -0.12 0.1 0 -0.1 0.85"/>
      <geom name="shoe_left" type="box" size="0.14 0.055 0.05" pos="0.04 0.12 0.05"
            rgba="0.95 0.95 0.95 1"/>
      <geom name="shoe_right" type="box" size="0.14 0.055 0.05" pos="0.04 -0.12 0.05"
            rgba="0.95 0.95 0.95 1"/>
      <geom name="shorts" type="box" size="0.12 0.2 0.14" pos="0 0 0.95" rgba="0.1 0.1 0.3 1"/>
      <geom name="torso" type="capsule" size="0.17" fromto="0 0 1.1 0 0 1.45"
            rgba="0.9 0.9 0.95 1"/>
      <geom name="head" type="sphere" size="0.11" pos="0 0 1.72"/>
    </body>
  </worldbody>
</mujoco>

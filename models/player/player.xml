<!--
  A scripted player: a kinematic obstacle that walks a path (sim/scene.py makes its attachment
  frame a mocap body, since MuJoCo wants mocap bodies as children of the world). Legs and shoes
  are what the robot's low cameras see; the rest makes the silhouette. An adult of 1.80 m, every
  size in README.md. Collides with the car (2) and balls (4). Player frame: on the ground
  between the feet, x forward.

  The shirt (torso and shoulders), shorts and shoes are coloured by the scenario's kit (sim/players.py KITS,
  applied by sim/scene.py); the colours here are the white kit's, for the file on its own. Skin:
  legs, arms, head.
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
      <geom name="shorts" type="box" size="0.12 0.2 0.14" pos="0 0 0.95"
            rgba="0.93 0.93 0.95 1"/>
      <geom name="torso" type="ellipsoid" size="0.125 0.19 0.34" pos="0 0 1.28"
            rgba="0.93 0.93 0.95 1"/>
      <geom name="shoulders" type="capsule" size="0.065" fromto="0 -0.17 1.43 0 0.17 1.43"
            rgba="0.93 0.93 0.95 1"/>
      <geom name="head" type="ellipsoid" size="0.1 0.08 0.115" pos="0 0 1.685"/>
      <!-- Arms hang at the sides, hands slightly forward; the forearm capsule takes the hand. -->
      <geom name="upper_arm_left" type="capsule" size="0.045"
            fromto="0 0.2 1.45 0.03 0.22 1.14"/>
      <geom name="upper_arm_right" type="capsule" size="0.045"
            fromto="0 -0.2 1.45 0.03 -0.22 1.14"/>
      <geom name="forearm_left" type="capsule" size="0.04"
            fromto="0.03 0.22 1.14 0.1 0.21 0.76"/>
      <geom name="forearm_right" type="capsule" size="0.04"
            fromto="0.03 -0.22 1.14 0.1 -0.21 0.76"/>
    </body>
  </worldbody>
</mujoco>

<!-- A tree behind the fence: a distractor for the detectors (round, green, far away). -->
<mujoco model="tree">
  <worldbody>
    <geom name="trunk" type="cylinder" size="0.15 2.0" pos="0 0 2.0" rgba="0.35 0.25 0.15 1"
          contype="0" conaffinity="0"/>
    <geom name="canopy" type="ellipsoid" size="2.2 2.2 2.6" pos="0 0 5.6"
          rgba="0.16 0.32 0.12 1" contype="0" conaffinity="0"/>
  </worldbody>
</mujoco>

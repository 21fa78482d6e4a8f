<!--
  Tennis net and posts (ITF Rules of Tennis, Rule 1). Numbers: README.md; tests check them
  against ballbot/geometry.py. Net frame: origin on the ground at the centre of the net,
  y along the net.
-->
<mujoco model="net">
  <compiler angle="radian"/>

  <default>
    <default class="net">
      <!-- Collides with the car (2) and balls (4). Felt on netting: soft, lossy, grippy. -->
      <geom contype="1" conaffinity="6" friction="0.8 0.005 0.0001" solref="0.03 1"
            rgba="0.08 0.08 0.08 0.45"/>
    </default>
    <default class="band">
      <geom type="mesh" contype="0" conaffinity="0" group="1" rgba="0.95 0.95 0.95 1"/>
    </default>
  </default>

  <asset>
    <!-- Each half of the net is a 2 cm slab with a straight top cord from 0.914 m at the
         centre strap to 1.07 m at the post centre 6.399 m out: convex, so it collides exactly. -->
    <mesh name="net_left" vertex="-0.01 0 0  0.01 0 0  -0.01 0 0.914  0.01 0 0.914
                                  -0.01 6.399 0  0.01 6.399 0  -0.01 6.399 1.07  0.01 6.399 1.07"/>
    <mesh name="net_right" vertex="-0.01 0 0  0.01 0 0  -0.01 0 0.914  0.01 0 0.914
                                   -0.01 -6.399 0  0.01 -6.399 0  -0.01 -6.399 1.07  0.01 -6.399 1.07"/>
    <!-- The white band over the cord: 6 cm deep (ITF: 5-6.35 cm). -->
    <mesh name="band_left" vertex="-0.011 0 0.854  0.011 0 0.854  -0.011 0 0.915  0.011 0 0.915
                                   -0.011 6.399 1.01  0.011 6.399 1.01  -0.011 6.399 1.071  0.011 6.399 1.071"/>
    <mesh name="band_right" vertex="-0.011 0 0.854  0.011 0 0.854  -0.011 0 0.915  0.011 0 0.915
                                    -0.011 -6.399 1.01  0.011 -6.399 1.01  -0.011 -6.399 1.071  0.011 -6.399 1.071"/>
  </asset>

  <worldbody>
    <geom name="net_left" class="net" type="mesh" mesh="net_left"/>
    <geom name="net_right" class="net" type="mesh" mesh="net_right"/>
    <geom name="band_left" class="band" mesh="band_left"/>
    <geom name="band_right" class="band" mesh="band_right"/>
    <geom name="centre_strap" class="band" type="box" size="0.012 0.025 0.457" pos="0 0 0.457"/>
    <geom name="post_left" class="net" type="cylinder" size="0.04 0.535" pos="0 6.399 0.535"
          rgba="0.1 0.25 0.15 1"/>
    <geom name="post_right" class="net" type="cylinder" size="0.04 0.535" pos="0 -6.399 0.535"
          rgba="0.1 0.25 0.15 1"/>
  </worldbody>
</mujoco>

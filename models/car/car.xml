<!--
  Ballbot: a 1:10 RC sedan with a two-roller ball pickup and a pan/tilt stereo rig.
  Every number is sourced in README.md; sim/scene.py attaches this model on a freejoint.

  Robot frame: origin on the ground under the rear-axle centre, x forward, y left, z up.
  Collision bits: 1 world, 2 car, 4 balls, 8 players. Car geoms never collide with each other.
-->
<mujoco model="car">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="car">
      <geom contype="2" conaffinity="13" friction="0.3 0.005 0.0001" density="0"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
      <!-- Polycarbonate sheet of the pickup: smooth, low friction, so balls slide along it. -->
      <default class="pickup">
        <geom rgba="0.75 0.85 0.95 0.35" friction="0.25 0.005 0.0001" group="1"/>
      </default>
      <!-- Rubber tyres on an acrylic hard court; solref 0.008 sags the car ~0.5 mm. The
           collision shape is an ellipsoid: one contact per tyre (a cylinder makes two, at its
           rim edges), which halves the friction constraints and the solver's work. -->
      <default class="tyre">
        <geom type="ellipsoid" size="0.0325 0.013 0.0325" friction="0.9 0.005 0.0001"
              rgba="0.08 0.08 0.08 1" mass="0.045" condim="3" solref="0.008 1" group="3"/>
        <default class="tyre_visual">
          <geom type="cylinder" size="0.0325 0.013" euler="1.5707963 0 0" contype="0"
                conaffinity="0" group="2" mass="0"/>
        </default>
        <joint type="hinge" axis="0 1 0" damping="1e-5" frictionloss="0.002"/>
      </default>
      <!-- Rubber-sleeved rollers: high friction, soft enough to squeeze a ball by a few mm. -->
      <default class="roller">
        <geom type="cylinder" euler="1.5707963 0 0" friction="1.2 0.005 0.0001" priority="2"
              solref="0.01 0.8" rgba="0.12 0.12 0.12 1" condim="3"/>
        <joint type="hinge" axis="0 1 0" armature="2e-4" damping="1e-4" frictionloss="0.02"/>
        <!-- Pololu 25D 75:1 HP gearmotor on 7.2 V behind a 2:1 timing belt: stall 0.55 N m,
             free speed 32.7 rad/s at the roller. Torque = stall * (u - omega / free): an idle
             relay (u = 0) shorts the motor, which brakes the roller. -->
        <general gainprm="0.55" biasprm="0 0 -0.01682" biastype="affine" ctrlrange="-1 1"/>
      </default>
      <default class="mount_servo">
        <joint type="hinge" range="-1.5707963 1.5707963" armature="5e-4" damping="0.02"/>
        <position kp="4" dampratio="1" ctrlrange="-1.5707963 1.5707963"
                  forcerange="-0.6 0.6"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="chassis" childclass="car">
      <!-- 3.365 kg of the robot's 4.0 kg: base, battery, motor, plates, pickup structure. -->
      <inertial pos="0.12 0 0.05" mass="3.365" diaginertia="0.0119 0.0467 0.0550"/>
      <site name="imu" pos="0.13 0 0.06" size="0.008" rgba="1 0 0 1" group="4"/>

      <!-- Collision: the lower deck. The rest of the chassis sits above it. -->
      <geom name="deck" type="box" size="0.175 0.085 0.004" pos="0.115 0 0.014"
            rgba="0.15 0.15 0.17 1"/>
      <geom name="battery" class="visual" type="box" size="0.07 0.024 0.012" pos="0.03 0 0.03"
            rgba="0.1 0.25 0.7 1"/>
      <geom name="motor" class="visual" type="cylinder" size="0.018 0.025" pos="0.04 0.045 0.036"
            euler="1.5707963 0 0" rgba="0.7 0.7 0.72 1"/>
      <geom name="upper_plate" class="visual" type="box" size="0.09 0.08 0.003" pos="0.03 0 0.075"
            rgba="0.9 0.9 0.88 1"/>
      <geom name="pandaboard" class="visual" type="box" size="0.057 0.051 0.008"
            pos="0.0 0 0.087" rgba="0.1 0.45 0.2 1"/>
      <geom name="arduino" class="visual" type="box" size="0.05 0.027 0.006" pos="0.08 0.045 0.084"
            rgba="0.05 0.35 0.6 1"/>
      <geom name="standoff_fl" class="visual" type="cylinder" size="0.004 0.03" pos="0.11 0.07 0.045"
            rgba="0.7 0.7 0.7 1"/>
      <geom name="standoff_fr" class="visual" type="cylinder" size="0.004 0.03" pos="0.11 -0.07 0.045"
            rgba="0.7 0.7 0.7 1"/>
      <geom name="standoff_rl" class="visual" type="cylinder" size="0.004 0.03" pos="-0.05 0.07 0.045"
            rgba="0.7 0.7 0.7 1"/>
      <geom name="standoff_rr" class="visual" type="cylinder" size="0.004 0.03" pos="-0.05 -0.07 0.045"
            rgba="0.7 0.7 0.7 1"/>
      <geom name="rear_bumper" type="box" size="0.008 0.09 0.012" pos="-0.052 0 0.03"
            rgba="0.1 0.1 0.1 1"/>
      <geom name="mast" class="visual" type="cylinder" size="0.008 0.09" pos="0.10 0 0.17"
            rgba="0.75 0.75 0.78 1"/>

      <!-- The ball tube: 10 degrees down towards the rollers, 80 mm square inside, two balls
           deep behind the roller pinch, which holds the third. Its floor starts just behind
           the bottom roller. -->
      <body name="tube" pos="0.3072 0 0.037" euler="0 0.17453293 0">
        <geom name="tube_floor" class="pickup" type="box" size="0.07 0.048 0.003"
              pos="-0.07 0 -0.003"/>
        <geom name="tube_wall_left" class="pickup" type="box" size="0.07 0.004 0.045"
              pos="-0.07 0.044 0.04"/>
        <geom name="tube_wall_right" class="pickup" type="box" size="0.07 0.004 0.045"
              pos="-0.07 -0.044 0.04"/>
        <geom name="tube_roof" class="pickup" type="box" size="0.05 0.048 0.003"
              pos="-0.09 0 0.083"/>
        <geom name="tube_end" class="pickup" type="box" size="0.003 0.048 0.045"
              pos="-0.14 0 0.04"/>
      </body>
      <!-- Hood over the top roller, so no ball can ride over it. -->
      <geom name="hood" class="pickup" type="box" size="0.065 0.052 0.003" pos="0.35 0 0.122"/>
      <!-- The funnel: 24 cm between the guides at the mouth (the paper's opening), converging
           to the 8.8 cm throat, whose side plates carry the rollers and lead into the tube. -->
      <geom name="side_plate_left" class="pickup" type="box" size="0.045 0.003 0.05"
            pos="0.35 0.049 0.06"/>
      <geom name="side_plate_right" class="pickup" type="box" size="0.045 0.003 0.05"
            pos="0.35 -0.049 0.06"/>
      <geom name="funnel_left" class="pickup" type="box" size="0.0545 0.003 0.032"
            pos="0.43 0.083 0.042" euler="0 0 0.747"/>
      <geom name="funnel_right" class="pickup" type="box" size="0.0545 0.003 0.032"
            pos="0.43 -0.083 0.042" euler="0 0 -0.747"/>

      <body name="rear_left_wheel" pos="0 0.08 0.0325" childclass="tyre">
        <joint name="rear_left_wheel" armature="1.5e-4"/>
        <geom name="rear_left_tyre"/>
        <geom name="rear_left_tyre_visual" class="tyre_visual"/>
      </body>
      <body name="rear_right_wheel" pos="0 -0.08 0.0325" childclass="tyre">
        <joint name="rear_right_wheel" armature="1.5e-4"/>
        <geom name="rear_right_tyre"/>
        <geom name="rear_right_tyre_visual" class="tyre_visual"/>
      </body>

      <!-- A virtual steering joint: the servo drives it; joint equalities tie each knuckle to it
           with the Ackermann polynomial (README: fit to ideal Ackermann, max error 6e-5 rad). -->
      <body name="steering" pos="0.257 0 0.0325">
        <joint name="steering" type="hinge" axis="0 0 1" range="-0.3519 0.3519" armature="1e-4"
               damping="0.005"/>
        <inertial pos="0 0 0" mass="0.005" diaginertia="1e-6 1e-6 1e-6"/>
      </body>
      <body name="front_left_knuckle" pos="0.257 0.08 0.0325">
        <joint name="front_left_steer" type="hinge" axis="0 0 1" range="-0.45 0.45"
               damping="0.002"/>
        <inertial pos="0 0 0" mass="0.02" diaginertia="4e-6 4e-6 4e-6"/>
        <body name="front_left_wheel" childclass="tyre">
          <joint name="front_left_wheel"/>
          <geom name="front_left_tyre"/>
          <geom name="front_left_tyre_visual" class="tyre_visual"/>
        </body>
      </body>
      <body name="front_right_knuckle" pos="0.257 -0.08 0.0325">
        <joint name="front_right_steer" type="hinge" axis="0 0 1" range="-0.45 0.45"
               damping="0.002"/>
        <inertial pos="0 0 0" mass="0.02" diaginertia="4e-6 4e-6 4e-6"/>
        <body name="front_right_wheel" childclass="tyre">
          <joint name="front_right_wheel"/>
          <geom name="front_right_tyre"/>
          <geom name="front_right_tyre_visual" class="tyre_visual"/>
        </body>
      </body>

      <!-- Pickup rollers across the 9.2 cm throat behind the funnel. The top one reaches forward
           and down to wring a ball on the ground under it; the pinch between the two lifts it
           into the tube. -->
      <body name="bottom_roller" pos="0.31 0 0.02" childclass="roller">
        <joint name="bottom_roller"/>
        <geom name="bottom_roller" size="0.014 0.046" mass="0.02"/>
      </body>
      <body name="top_roller" pos="0.382 0 0.085" childclass="roller">
        <joint name="top_roller"/>
        <geom name="top_roller" size="0.025 0.046" mass="0.03"/>
      </body>

      <!-- Pan/tilt mount: both camera centres on the tilt axis, 0.30 m above the ground. -->
      <body name="pan" pos="0.10 0 0.26" childclass="mount_servo">
        <joint name="pan" axis="0 0 1"/>
        <geom name="pan_servo" class="visual" type="box" size="0.02 0.01 0.018" pos="0 0 0.0"
              rgba="0.1 0.1 0.1 1" mass="0.06"/>
        <inertial pos="0 0 0" mass="0.06" diaginertia="2e-5 2e-5 2e-5"/>
        <body name="tilt" pos="0 0 0.04">
          <joint name="tilt" axis="0 1 0"/>
          <inertial pos="0 0 0" mass="0.30" diaginertia="8e-4 1e-4 8e-4"/>
          <geom name="bracket" class="visual" type="box" size="0.006 0.1 0.008" pos="-0.035 0 0"
                rgba="0.75 0.75 0.78 1"/>
          <geom name="ps_eye_left" class="visual" type="box" size="0.012 0.04 0.022"
                pos="-0.016 0.081 0" rgba="0.05 0.05 0.05 1"/>
          <geom name="ps_eye_right" class="visual" type="box" size="0.012 0.04 0.022"
                pos="-0.016 -0.081 0" rgba="0.05 0.05 0.05 1"/>
          <!-- PS Eye at 320x240, 75 degree diagonal: f = 200 px / tan(37.5 deg). MuJoCo
               cameras look along -Z with +Y up: xyaxes puts -Z forward (+x), +Y up (+z). -->
          <camera name="cam_left" pos="0 0.081 0" xyaxes="0 -1 0 0 0 1" resolution="320 240"
                  sensorsize="0.0036 0.0027" focalpixel="260.645 260.645" principalpixel="0 0"/>
          <camera name="cam_right" pos="0 -0.081 0" xyaxes="0 -1 0 0 0 1" resolution="320 240"
                  sensorsize="0.0036 0.0027" focalpixel="260.645 260.645" principalpixel="0 0"/>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <!-- Knuckles and wheels sit inside the chassis' bounding volume; only parent-child pairs are
         filtered by MuJoCo, so say it explicitly (the collision bits also keep them apart). -->
    <exclude body1="chassis" body2="front_left_knuckle"/>
    <exclude body1="chassis" body2="front_right_knuckle"/>
    <exclude body1="chassis" body2="front_left_wheel"/>
    <exclude body1="chassis" body2="front_right_wheel"/>
  </contact>

  <tendon>
    <!-- Open differential: equal torque on both rear wheels; its length is the mean wheel
         angle, so tendon velocity times the wheel radius is the axle-centre speed. -->
    <fixed name="rear_differential">
      <joint joint="rear_left_wheel" coef="0.5"/>
      <joint joint="rear_right_wheel" coef="0.5"/>
    </fixed>
  </tendon>

  <equality>
    <joint name="ackermann_left" joint1="front_left_steer" joint2="steering"
           polycoef="0 1.00032 0.311495 0.0849226 -0.0798858" solref="0.005 1"/>
    <joint name="ackermann_right" joint1="front_right_steer" joint2="steering"
           polycoef="0 1.00032 -0.311495 0.0849226 0.0798858" solref="0.005 1"/>
  </equality>

  <actuator>
    <!-- RS-540 (7.2 V, 34 A stall, 16,000 rpm free) behind a Pololu Simple 18v25 (duty u in
         [-1, 1], 25 A limit) through an 8.4:1 final drive. Motor torque
         kt (7.2 u - ke w) / R with kt = ke = 4.297e-3 V s/rad, R = 0.2118 ohm. -->
    <general name="drive_motor" tendon="rear_differential" gear="8.4" gainprm="0.14610"
             biasprm="0 0 -8.720e-5" biastype="affine" ctrlrange="-1 1"
             forcerange="-0.1074 0.1074"/>
    <!-- A 10 kg cm (1 N m) high-torque hobby servo on the virtual steering joint; its slew
         limit is the firmware's. -->
    <position name="steering" joint="steering" kp="30" dampratio="1" ctrlrange="-0.3519 0.3519"
              forcerange="-1 1"/>
    <general name="top_roller" joint="top_roller" class="roller"/>
    <general name="bottom_roller" joint="bottom_roller" class="roller"/>
    <position name="pan" joint="pan" class="mount_servo"/>
    <position name="tilt" joint="tilt" class="mount_servo"/>
  </actuator>

  <sensor>
    <!-- Yaw rate: noise, bias drift and quantization are added in sim/sensors.py (MuJoCo ignores
         sensor noise since 3.1.4). -->
    <gyro name="imu_gyro" site="imu"/>
    <tendonpos name="rear_differential_angle" tendon="rear_differential"/>
  </sensor>
</mujoco>

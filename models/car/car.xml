<!--
  Ballbot: a 1:10 RC sedan with a two-roller ball pickup and a pan/tilt stereo rig.
  Every number is sourced in README.md; sim/scene.py attaches this model on a freejoint.

  Robot frame: origin on the ground under the rear-axle centre, x forward, y left, z up.
  Collision bits: 1 world, 2 car, 4 balls and loose stones, 8 players. Car geoms never collide with
  each other.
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
        <!-- Each tyre's lateral slip: a slide along the axle between the hub and the tyre,
             damped by the slip-angle law (sim/world.py sets the damping and takes the slide's
             travel back to zero as it goes; the court contact sticks below mu F_z, slides
             past it). -->
        <default class="tyre_slip">
          <joint type="slide" axis="0 1 0" damping="100" frictionloss="0" armature="0"/>
        </default>
        <!-- The tyre's load: a touch site around the wheel (contacts on the wheel body). -->
        <site type="sphere" size="0.04" group="4" rgba="0 0 1 0.2"/>
      </default>
      <!-- Contact patches: on the ground under each wheel centre, in a frame that steers with
           the wheel and neither spins nor slips (x rolling, y along the axle). Their
           velocimeters give the rolling speed that scales the tyres' slip law. -->
      <default class="patch">
        <site type="sphere" size="0.006" group="4" rgba="1 0 1 1"/>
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
           deep behind the roller pinch, which holds the third. In front of its walls, behind
           the pinch, a tray as wide as the rollers: its two halves tip 7 degrees down to the
           centre line and two rear guides converge from the side plates to the tube walls, so a
           ball the rollers drive in anywhere across the 24 cm is pushed into the tube. -->
      <body name="tube" pos="0.3072 0 0.037" euler="0 0.17453293 0">
        <geom name="tube_floor" class="pickup" type="box" size="0.07 0.048 0.003"
              pos="-0.07 0 -0.003"/>
        <geom name="tube_wall_left" class="pickup" type="box" size="0.035 0.004 0.045"
              pos="-0.105 0.044 0.04"/>
        <geom name="tube_wall_right" class="pickup" type="box" size="0.035 0.004 0.045"
              pos="-0.105 -0.044 0.04"/>
        <geom name="tube_roof" class="pickup" type="box" size="0.05 0.048 0.003"
              pos="-0.09 0 0.083"/>
        <geom name="tube_end" class="pickup" type="box" size="0.003 0.048 0.045"
              pos="-0.14 0 0.04"/>
        <geom name="tray_left" class="pickup" type="box" size="0.04 0.0605 0.003"
              pos="-0.04 0.0604 0.0044" euler="0.12217 0 0"/>
        <geom name="tray_right" class="pickup" type="box" size="0.04 0.0605 0.003"
              pos="-0.04 -0.0604 0.0044" euler="-0.12217 0 0"/>
        <geom name="rear_guide_left" class="pickup" type="box" size="0.0447 0.003 0.03"
              pos="-0.055 0.084 0.025" euler="0 0 -0.97658"/>
        <geom name="rear_guide_right" class="pickup" type="box" size="0.0447 0.003 0.03"
              pos="-0.055 -0.084 0.025" euler="0 0 0.97658"/>
      </body>
      <!-- Hood over the top roller, so no ball can ride over it. -->
      <geom name="hood" class="pickup" type="box" size="0.065 0.12 0.003" pos="0.35 0 0.122"/>
      <!-- Side plates 24 cm apart (the paper's roller opening): they carry both rollers and run
           on as straight guides to the mouth, 0.475 m ahead of the rear axle. -->
      <geom name="side_plate_left" class="pickup" type="box" size="0.065 0.0025 0.051"
            pos="0.355 0.1225 0.059"/>
      <geom name="side_plate_right" class="pickup" type="box" size="0.065 0.0025 0.051"
            pos="0.355 -0.1225 0.059"/>
      <geom name="guide_left" class="pickup" type="box" size="0.02625 0.0025 0.031"
            pos="0.44625 0.1225 0.039"/>
      <geom name="guide_right" class="pickup" type="box" size="0.02625 0.0025 0.031"
            pos="0.44625 -0.1225 0.039"/>
      <!-- Rounded leading edges: a ball meeting one is turned in or out, not pushed ahead. -->
      <geom name="guide_edge_left" class="pickup" type="cylinder" size="0.0025 0.031"
            pos="0.4725 0.1225 0.039"/>
      <geom name="guide_edge_right" class="pickup" type="cylinder" size="0.0025 0.031"
            pos="0.4725 -0.1225 0.039"/>

      <body name="rear_left_wheel" pos="0 0.08 0.0325" childclass="tyre">
        <joint name="rear_left_tyre_slip" class="tyre_slip"/>
        <joint name="rear_left_wheel" armature="1.5e-4"/>
        <geom name="rear_left_tyre"/>
        <site name="rear_left_tyre_load"/>
        <geom name="rear_left_tyre_visual" class="tyre_visual"/>
      </body>
      <body name="rear_right_wheel" pos="0 -0.08 0.0325" childclass="tyre">
        <joint name="rear_right_tyre_slip" class="tyre_slip"/>
        <joint name="rear_right_wheel" armature="1.5e-4"/>
        <geom name="rear_right_tyre"/>
        <site name="rear_right_tyre_load"/>
        <geom name="rear_right_tyre_visual" class="tyre_visual"/>
      </body>

      <site name="rear_left_patch" class="patch" pos="0 0.08 0"/>
      <site name="rear_right_patch" class="patch" pos="0 -0.08 0"/>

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
        <site name="front_left_patch" class="patch" pos="0 0 -0.0325"/>
        <body name="front_left_wheel" childclass="tyre">
          <joint name="front_left_tyre_slip" class="tyre_slip"/>
          <joint name="front_left_wheel"/>
          <geom name="front_left_tyre"/>
          <site name="front_left_tyre_load"/>
          <geom name="front_left_tyre_visual" class="tyre_visual"/>
        </body>
      </body>
      <body name="front_right_knuckle" pos="0.257 -0.08 0.0325">
        <joint name="front_right_steer" type="hinge" axis="0 0 1" range="-0.45 0.45"
               damping="0.002"/>
        <inertial pos="0 0 0" mass="0.02" diaginertia="4e-6 4e-6 4e-6"/>
        <site name="front_right_patch" class="patch" pos="0 0 -0.0325"/>
        <body name="front_right_wheel" childclass="tyre">
          <joint name="front_right_tyre_slip" class="tyre_slip"/>
          <joint name="front_right_wheel"/>
          <geom name="front_right_tyre"/>
          <site name="front_right_tyre_load"/>
          <geom name="front_right_tyre_visual" class="tyre_visual"/>
        </body>
      </body>

      <!-- Pickup rollers across the whole 24 cm opening (23.8 cm long, 1 mm clear of each side
           plate). The top one reaches forward and down to wring a ball on the ground under it;
           the pinch between the two (61 mm gap: a 6 mm squeeze) lifts it into the tube. -->
      <body name="bottom_roller" pos="0.31 0 0.02" childclass="roller">
        <joint name="bottom_roller"/>
        <geom name="bottom_roller" size="0.014 0.119" mass="0.02"/>
      </body>
      <body name="top_roller" pos="0.386 0 0.085" childclass="roller">
        <joint name="top_roller"/>
        <geom name="top_roller" size="0.025 0.119" mass="0.03"/>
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
    <!-- What the tyres' slip law reads: each patch's velocity in its own frame (the rolling
         speed), each tyre's load. -->
    <velocimeter name="front_left_patch_velocity" site="front_left_patch"/>
    <velocimeter name="front_right_patch_velocity" site="front_right_patch"/>
    <velocimeter name="rear_left_patch_velocity" site="rear_left_patch"/>
    <velocimeter name="rear_right_patch_velocity" site="rear_right_patch"/>
    <touch name="front_left_tyre_load" site="front_left_tyre_load"/>
    <touch name="front_right_tyre_load" site="front_right_tyre_load"/>
    <touch name="rear_left_tyre_load" site="rear_left_tyre_load"/>
    <touch name="rear_right_tyre_load" site="rear_right_tyre_load"/>
  </sensor>
</mujoco>

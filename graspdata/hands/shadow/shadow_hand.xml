<!-- Shadow Dexterous Hand (right hand), a MuJoCo model written for graspdata from the numbers
     of the OpenAI/gymnasium-robotics Shadow Hand model (Apache-2.0; see README.md for the
     source of every number and every departure).
     Frames: the root body "hand_base" is the source model's palm body: the fingers point +z,
     the palm faces -y, the thumb sits on +x. Finger joints J4 (abduction) turn about +y,
     J3..J1 (flexion) about +x; positive flexion curls a finger towards the palm (-y). -->
<mujoco model="shadow">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="shadow">
      <joint armature="0.001" damping="0.1" solreflimit="0.004 1" solimplimit="0.95 0.99 0.001"/>
      <position kp="5" inheritrange="1"/>
      <site group="4" rgba="0.9 0.2 0.2 1"/>

      <default class="collision">
        <geom group="3" contype="1" conaffinity="2" condim="4" friction="0.8 0.005 0.0001"
              solref="0.005 1" solimp="0.95 0.99 0.001" density="0" rgba="0.4 0.6 0.9 0.5"/>
        <default class="proximal_collision">
          <geom type="capsule" size="0.01 0.0225" pos="0 0 0.0225"/>
        </default>
        <default class="middle_collision">
          <geom type="capsule" size="0.00805 0.0125" pos="0 0 0.0125"/>
        </default>
        <default class="distal_collision">
          <geom type="capsule" size="0.00705 0.012" pos="0 0 0.012"/>
        </default>
      </default>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0" rgba="0.2 0.2 0.22 1"/>
      </default>

      <!-- Finger joints: J4 abduction, J3 MCP, J2 PIP, J1 DIP (J1 follows J2). -->
      <default class="finger_j4">
        <joint axis="0 1 0" range="-0.349 0.349"/>
        <position forcerange="-0.9 0.9"/>
      </default>
      <default class="finger_j3">
        <joint axis="1 0 0" range="0 1.571"/>
        <position forcerange="-0.9 0.9"/>
      </default>
      <default class="finger_j2">
        <joint axis="1 0 0" range="0 1.571"/>
        <position forcerange="-0.7245 0.7245"/>
      </default>
      <default class="finger_j1">
        <joint axis="1 0 0" range="0 1.571"/>
      </default>
      <default class="lf_j5">
        <joint axis="0.571 0 0.821" range="0 0.785"/>
        <position forcerange="-0.9 0.9"/>
      </default>
      <!-- Thumb joints: J5 rotation (opposition), J4 abduction towards the palm, J3 hub,
           J2 middle, J1 distal flexion. -->
      <default class="th_j5">
        <joint axis="0 0 -1" range="-1.047 1.047"/>
        <position forcerange="-2.3722 2.3722"/>
      </default>
      <default class="th_j4">
        <joint axis="1 0 0" range="0 1.222"/>
        <position forcerange="-1.45 1.45"/>
      </default>
      <default class="th_j3">
        <joint axis="1 0 0" range="-0.209 0.209"/>
        <position forcerange="-0.99 0.99"/>
      </default>
      <default class="th_j2">
        <joint axis="0 1 0" range="-0.524 0.524"/>
        <position forcerange="-0.99 0.99"/>
      </default>
      <default class="th_j1">
        <joint axis="0 1 0" range="-1.571 0"/>
        <position forcerange="-0.81 0.81"/>
      </default>
      <default class="coupling">
        <equality solref="0.005 1" solimp="0.99 0.999 0.001"/>
      </default>
      <default class="tip">
        <site type="sphere" size="0.004" rgba="0.2 0.9 0.2 1"/>
      </default>
      <default class="palm_site">
        <site type="box" size="0.02 0.02 0.001" rgba="0.2 0.2 0.9 0.5"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- Kinematic wrist target: move this body, the weld drags the hand along. -->
    <body name="wrist_mocap" mocap="true"/>
    <body name="hand_base" childclass="shadow" gravcomp="1">
      <freejoint name="hand_root"/>
      <inertial pos="0.006 0 0.036" mass="0.3" diaginertia="0.001 0.001 0.001"/>
      <geom name="palm_collision" class="collision" type="box" pos="0.011 0 0.038" size="0.032 0.0111 0.049"/>
      <geom name="palm_ulnar_collision" class="collision" type="box" pos="-0.032 0 0.014" size="0.011 0.0111 0.025"/>
      <geom name="palm_visual" class="visual" type="box" pos="0.011 0 0.038" size="0.032 0.0111 0.049"/>
      <geom name="palm_ulnar_visual" class="visual" type="box" pos="-0.032 0 0.014" size="0.011 0.0111 0.025"/>
      <!-- Palm frame: on the palm surface, z = approach axis (palm normal, -y), x = towards the fingers (+z). -->
      <site name="palm" class="palm_site" pos="0 -0.0111 0.05" xyaxes="0 0 1 -1 0 0"/>

      <body name="ff_knuckle" pos="0.033 0 0.095" gravcomp="1">
        <inertial pos="0 0 0" mass="0.008" diaginertia="1e-05 1e-05 1e-05"/>
        <joint name="ff_j4" class="finger_j4"/>
        <body name="ff_proximal" gravcomp="1">
          <inertial pos="0 0 0.023" mass="0.014" diaginertia="1e-05 1e-05 1e-05"/>
          <joint name="ff_j3" class="finger_j3"/>
          <geom name="ff_proximal_collision" class="proximal_collision"/>
          <geom name="ff_proximal_visual" class="visual" type="capsule" size="0.01 0.0225" pos="0 0 0.0225"/>
          <body name="ff_middle" pos="0 0 0.045" gravcomp="1">
            <inertial pos="0 0 0.011" mass="0.012" diaginertia="1e-05 1e-05 1e-05"/>
            <joint name="ff_j2" class="finger_j2"/>
            <geom name="ff_middle_collision" class="middle_collision"/>
            <geom name="ff_middle_visual" class="visual" type="capsule" size="0.00805 0.0125" pos="0 0 0.0125"/>
            <body name="ff_distal" pos="0 0 0.025" gravcomp="1">
              <inertial pos="0 0 0.015" mass="0.01" diaginertia="1e-05 1e-05 1e-05"/>
              <joint name="ff_j1" class="finger_j1"/>
              <geom name="ff_distal_collision" class="distal_collision"/>
              <geom name="ff_distal_visual" class="visual" type="capsule" size="0.00705 0.012" pos="0 0 0.012"/>
              <site name="ff_tip" class="tip" pos="0 0 0.026"/>
            </body>
          </body>
        </body>
      </body>

      <body name="mf_knuckle" pos="0.011 0 0.099" gravcomp="1">
        <inertial pos="0 0 0" mass="0.008" diaginertia="1e-05 1e-05 1e-05"/>
        <joint name="mf_j4" class="finger_j4"/>
        <body name="mf_proximal" gravcomp="1">
          <inertial pos="0 0 0.023" mass="0.014" diaginertia="1e-05 1e-05 1e-05"/>
          <joint name="mf_j3" class="finger_j3"/>
          <geom name="mf_proximal_collision" class="proximal_collision"/>
          <geom name="mf_proximal_visual" class="visual" type="capsule" size="0.01 0.0225" pos="0 0 0.0225"/>
          <body name="mf_middle" pos="0 0 0.045" gravcomp="1">
            <inertial pos="0 0 0.012" mass="0.012" diaginertia="1e-05 1e-05 1e-05"/>
            <joint name="mf_j2" class="finger_j2"/>
            <geom name="mf_middle_collision" class="middle_collision"/>
            <geom name="mf_middle_visual" class="visual" type="capsule" size="0.00805 0.0125" pos="0 0 0.0125"/>
            <body name="mf_distal" pos="0 0 0.025" gravcomp="1">
              <inertial pos="0 0 0.015" mass="0.01" diaginertia="1e-05 1e-05 1e-05"/>
              <joint name="mf_j1" class="finger_j1"/>
              <geom name="mf_distal_collision" class="distal_collision"/>
              <geom name="mf_distal_visual" class="visual" type="capsule" size="0.00705 0.012" pos="0 0 0.012"/>
              <site name="mf_tip" class="tip" pos="0 0 0.026"/>
            </body>
          </body>
        </body>
      </body>

      <body name="rf_knuckle" pos="-0.011 0 0.095" gravcomp="1">
        <inertial pos="0 0 0" mass="0.008" diaginertia="1e-05 1e-05 1e-05"/>
        <joint name="rf_j4" class="finger_j4"/>
        <body name="rf_proximal" gravcomp="1">
          <inertial pos="0 0 0.023" mass="0.014" diaginertia="1e-05 1e-05 1e-05"/>
          <joint name="rf_j3" class="finger_j3"/>
          <geom name="rf_proximal_collision" class="proximal_collision"/>
          <geom name="rf_proximal_visual" class="visual" type="capsule" size="0.01 0.0225" pos="0 0 0.0225"/>
          <body name="rf_middle" pos="0 0 0.045" gravcomp="1">
            <inertial pos="0 0 0.012" mass="0.012" diaginertia="1e-05 1e-05 1e-05"/>
            <joint name="rf_j2" class="finger_j2"/>
            <geom name="rf_middle_collision" class="middle_collision"/>
            <geom name="rf_middle_visual" class="visual" type="capsule" size="0.00805 0.0125" pos="0 0 0.0125"/>
            <body name="rf_distal" pos="0 0 0.025" gravcomp="1">
              <inertial pos="0 0 0.015" mass="0.01" diaginertia="1e-05 1e-05 1e-05"/>
              <joint name="rf_j1" class="finger_j1"/>
              <geom name="rf_distal_collision" class="distal_collision"/>
              <geom name="rf_distal_visual" class="visual" type="capsule" size="0.00705 0.012" pos="0 0 0.012"/>
              <site name="rf_tip" class="tip" pos="0 0 0.026"/>
            </body>
          </body>
        </body>
      </body>

      <body name="lf_metacarpal" pos="-0.017 0 0.044" gravcomp="1">
        <inertial pos="-0.014 0.001 0.014" mass="0.075" diaginertia="1e-05 1e-05 1e-05"/>
        <joint name="lf_j5" class="lf_j5"/>
        <geom name="lf_metacarpal_collision" class="collision" type="box" pos="-0.0165 0 0.01" size="0.0095 0.0111 0.025"/>
        <geom name="lf_metacarpal_visual" class="visual" type="box" pos="-0.0165 0 0.01" size="0.0095 0.0111 0.025"/>
        <body name="lf_knuckle" pos="-0.017 0 0.044" gravcomp="1">
          <inertial pos="0 0 0" mass="0.008" diaginertia="1e-05 1e-05 1e-05"/>
          <joint name="lf_j4" class="finger_j4"/>
          <body name="lf_proximal" gravcomp="1">
            <inertial pos="0 0 0.023" mass="0.014" diaginertia="1e-05 1e-05 1e-05"/>
            <joint name="lf_j3" class="finger_j3"/>
            <geom name="lf_proximal_collision" class="proximal_collision"/>
            <geom name="lf_proximal_visual" class="visual" type="capsule" size="0.01 0.0225" pos="0 0 0.0225"/>
            <body name="lf_middle" pos="0 0 0.045" gravcomp="1">
              <inertial pos="0 0 0.012" mass="0.012" diaginertia="1e-05 1e-05 1e-05"/>
              <joint name="lf_j2" class="finger_j2"/>
              <geom name="lf_middle_collision" class="middle_collision"/>
              <geom name="lf_middle_visual" class="visual" type="capsule" size="0.00805 0.0125" pos="0 0 0.0125"/>
              <body name="lf_distal" pos="0 0 0.025" gravcomp="1">
                <inertial pos="0 0 0.015" mass="0.01" diaginertia="1e-05 1e-05 1e-05"/>
                <joint name="lf_j1" class="finger_j1"/>
                <geom name="lf_distal_collision" class="distal_collision"/>
                <geom name="lf_distal_visual" class="visual" type="capsule" size="0.00705 0.012" pos="0 0 0.012"/>
                <site name="lf_tip" class="tip" pos="0 0 0.026"/>
              </body>
            </body>
          </body>
        </body>
      </body>

      <!-- thumb: base 45 degrees about y, on the radial (+x) side of the palm -->
      <body name="th_base" pos="0.034 -0.009 0.029" axisangle="0 1 0 0.785" gravcomp="1">
        <inertial pos="0 0 0" mass="0.01" diaginertia="1e-05 1e-05 1e-05"/>
        <joint name="th_j5" class="th_j5"/>
        <body name="th_proximal" gravcomp="1">
          <inertial pos="0 0 0.017" mass="0.016" diaginertia="1e-05 1e-05 1e-05"/>
          <joint name="th_j4" class="th_j4"/>
          <geom name="th_proximal_collision" class="collision" type="capsule" pos="0 0 0.019" size="0.013 0.019"/>
          <geom name="th_proximal_visual" class="visual" type="capsule" pos="0 0 0.019" size="0.013 0.019"/>
          <body name="th_hub" pos="0 0 0.038" gravcomp="1">
            <inertial pos="0 0 0" mass="0.002" diaginertia="1e-05 1e-05 1e-05"/>
            <joint name="th_j3" class="th_j3"/>
            <body name="th_middle" gravcomp="1">
              <inertial pos="0 0 0.016" mass="0.016" diaginertia="1e-05 1e-05 1e-05"/>
              <joint name="th_j2" class="th_j2"/>
              <geom name="th_middle_collision" class="collision" type="capsule" pos="0 0 0.016" size="0.011 0.016"/>
              <geom name="th_middle_visual" class="visual" type="capsule" pos="0 0 0.016" size="0.011 0.016"/>
              <body name="th_distal" pos="0 0 0.032" gravcomp="1">
                <inertial pos="0 0 0.016" mass="0.016" diaginertia="1e-05 1e-05 1e-05"/>
                <joint name="th_j1" class="th_j1"/>
                <geom name="th_distal_collision" class="collision" type="capsule" pos="0 0 0.013" size="0.00918 0.013"/>
                <geom name="th_distal_visual" class="visual" type="capsule" pos="0 0 0.013" size="0.00918 0.013"/>
                <site name="th_tip" class="tip" pos="0 0 0.0275"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <equality>
    <!-- Anchored at the palm's centre of mass (in hand_base), not at the world origin. -->
    <weld name="wrist_weld" body1="wrist_mocap" body2="hand_base" anchor="0.006 0 0.036"
          solref="0.01 1"/>
    <!-- J1 = J2: the tendon-coupled distal joint, rigid here (README: departures). -->
    <joint name="ff_j1_follows_j2" class="coupling" joint1="ff_j1" joint2="ff_j2"/>
    <joint name="mf_j1_follows_j2" class="coupling" joint1="mf_j1" joint2="mf_j2"/>
    <joint name="rf_j1_follows_j2" class="coupling" joint1="rf_j1" joint2="rf_j2"/>
    <joint name="lf_j1_follows_j2" class="coupling" joint1="lf_j1" joint2="lf_j2"/>
  </equality>

  <actuator>
    <position name="th_a5" class="th_j5" joint="th_j5"/>
    <position name="th_a4" class="th_j4" joint="th_j4"/>
    <position name="th_a3" class="th_j3" joint="th_j3"/>
    <position name="th_a2" class="th_j2" joint="th_j2"/>
    <position name="th_a1" class="th_j1" joint="th_j1"/>
    <position name="ff_a4" class="finger_j4" joint="ff_j4"/>
    <position name="ff_a3" class="finger_j3" joint="ff_j3"/>
    <position name="ff_a2" class="finger_j2" joint="ff_j2"/>
    <position name="mf_a4" class="finger_j4" joint="mf_j4"/>
    <position name="mf_a3" class="finger_j3" joint="mf_j3"/>
    <position name="mf_a2" class="finger_j2" joint="mf_j2"/>
    <position name="rf_a4" class="finger_j4" joint="rf_j4"/>
    <position name="rf_a3" class="finger_j3" joint="rf_j3"/>
    <position name="rf_a2" class="finger_j2" joint="rf_j2"/>
    <position name="lf_a5" class="lf_j5" joint="lf_j5"/>
    <position name="lf_a4" class="finger_j4" joint="lf_j4"/>
    <position name="lf_a3" class="finger_j3" joint="lf_j3"/>
    <position name="lf_a2" class="finger_j2" joint="lf_j2"/>
  </actuator>
</mujoco>

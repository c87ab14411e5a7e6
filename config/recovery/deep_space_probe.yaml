# Recovery table of the deep-space probe (docs/recovery.md): diagnosis -> action.
# Read by fdi_node and `spacecraft-fdi replay` (the file beside config/models/deep_space_probe.yaml);
# the probe's flight software in sim_node acts on the published actions (fdi/actions).
version: 1
interlock:
  margin: 0.5       # the best diagnosis' posterior must lead the runner-up's by this much
  settle_s: 1.0     # s without new evidence for `episode: settled`
rules:
  # a gyro on its rail or frozen: named by its channel monitor, act at once
  - name: gyro_monitor_exclude
    when: {component: [gyro1, gyro2, gyro3], type: RAIL}
    action: {kind: exclude_sensor}
    persistence: 2
    priority: 60
  - name: gyro_frozen_exclude
    when: {component: [gyro1, gyro2, gyro3], type: FROZEN}
    action: {kind: exclude_sensor}
    persistence: 2
    priority: 60
  # any other gyro fault (bias, drift, noise): once the diagnosis has held for 2 s
  - name: gyro_exclude
    when: {component: [gyro1, gyro2, gyro3], confirmed_s: 2.0, episode: settled}
    action: {kind: exclude_sensor}
    persistence: 5
    priority: 50
  # a UV channel stuck, frozen or biased: the estimator stops using it
  - name: uv_exclude
    when: {component: [uv_x, uv_y], confirmed_s: 2.0}
    action: {kind: exclude_sensor}
    persistence: 5
    priority: 40
  # a wheel's own fault (friction): switch it off, its axis to the redundant actuator
  - name: wheel_switch_off
    when: {fault: [f_w1, f_w2, f_w3], confirmed_s: 5.0, episode: settled}
    action: {kind: switch_unit, to: backup}
    persistence: 10
    priority: 30
  # a tachometer fault: stop using the wheel speed reading
  - name: tacho_exclude
    when: {fault: [f_w1.sensor, f_w2.sensor, f_w3.sensor], confirmed_s: 5.0}
    action: {kind: exclude_sensor}
    persistence: 10
    priority: 20

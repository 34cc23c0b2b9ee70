rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: 572000000
  starting_time:
    nanoseconds_since_epoch: 1800000000000000000
  message_count: 573
  topics_with_message_count:
  - topic_metadata:
      name: /brush_cell/llts/profile
      type: sensor_msgs/msg/PointCloud2
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 5
        reliability: best_effort
        durability: volatile
        deadline:
          sec: 0
          nsec: 0
        lifespan:
          sec: 0
          nsec: 0
        liveliness: system_default
        liveliness_lease_duration:
          sec: 0
          nsec: 0
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_9198cabf7da3796ae6fe19c4cb3bdd3525492988c70522628af5daa124bae2b5
    message_count: 573
  compression_format: ''
  compression_mode: ''
  relative_file_paths:
  - llts_scan_0.mcap
  files:
  - path: llts_scan_0.mcap
    starting_time:
      nanoseconds_since_epoch: 1800000000000000000
    duration:
      nanoseconds: 572000000
    message_count: 573
  custom_data:
    brush_cell.provenance: '{"created_utc": "2026-12-15T12:39:57+00:00", "device":
      null, "git_commit": "01aa0d29866c5b6d1c990e4026f00c4caf048f2e-dirty", "host":
      "vm", "numpy": "2.4.6", "overrides": [], "package": "brush-cell", "python":
      "3.11.7", "version": "0.1.0", "warp": "1.19.0"}'
    content: synthetic LLTS scan (brush_nodes.bag_samples.make_llts_sample)
    preset: easy
    seed: '0'
    pitch_dy_m: '1.0471975511965975e-05'
    pitch_dx_m: 1e-05
    body_radius_m: '0.05'
    line_rate_hz: '1000.0000000000002'
  ros_distro: jazzy

# comfort monitor (comfort_nodes/monitor_node) parameters; every name is declared with a range.
# ros2 run comfort_nodes monitor_node --ros-args --params-file monitor.yaml
/**:
  ros__parameters:
    imu_prefix: /imu/          # discover every sensor_msgs/Imu topic under this prefix
    discovery_period_s: 0.5
    qos_depth: 5000            # best-effort keep-last depth (batches arrive at once)
    mapping_file: ""           # shared with comfort-analyze; "" = /imu/<position>[_seat|_backrest]
    pipeline_config_file: ""   # ComfortPipeline configuration; "" = its defaults (as comfort-analyze)
    output_file: ""            # .jsonl or .csv copy of every output record
    max_batch_delay_s: 0.1     # windows are pushed when their hop completes; smaller only adds wake-ups and pushes
    stale_timeout_s: 1.0       # STALE within ~1.1 s (checked every 0.1 s)
    diagnostics_period_s: 1.0
    saturation_mps2: 156.9     # 16 g
    gap_factor: 1.5
    clock_jump_s: 1.0

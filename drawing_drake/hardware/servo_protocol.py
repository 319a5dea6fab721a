"""The project's servo protocol: joint targets through RTDE input registers.

The host streams, at the controller's rate, one RTDE input package:

- ``input_int_register_0``: the command, ``HOLD`` (stay where you are),
  ``SERVO`` (servo to the target) or ``STOP`` (decelerate and end);
- ``input_int_register_1``: a heartbeat the host increments every package;
  the controller stops the arm when it has not changed for
  ``watchdog_timeout`` seconds (a dead host stops the robot);
- ``input_double_register_0`` to ``_5``: the joint target (rad).

On a real controller ``SERVO_LOOP_SCRIPT`` (URScript, this project's own)
runs the loop with ``servoj``; the loopback emulator interprets the same
registers itself.
"""

HOLD, SERVO, STOP = 0, 1, 2
COMMAND = "input_int_register_0"
HEARTBEAT = "input_int_register_1"
TARGET = tuple(f"input_double_register_{i}" for i in range(6))
INPUTS = (COMMAND, HEARTBEAT, *TARGET)


def servo_loop_script(
    *, period: float, lookahead_time: float, gain: float, watchdog: float
) -> str:
    """The URScript servo loop for these settings."""
    return f"""def drawing_drake_servo():
  # The drawing-drake servo loop: joint targets from RTDE input registers.
  beat = read_input_integer_register(1)
  quiet = 0.0
  while True:
    command = read_input_integer_register(0)
    if command == {STOP}:
      break
    end
    now = read_input_integer_register(1)
    if now == beat:
      quiet = quiet + {period}
    else:
      quiet = 0.0
      beat = now
    end
    if quiet > {watchdog}:
      textmsg("drawing-drake: host silent, stopping")
      break
    end
    if command == {SERVO}:
      q = [read_input_float_register(0), read_input_float_register(1),
           read_input_float_register(2), read_input_float_register(3),
           read_input_float_register(4), read_input_float_register(5)]
      servoj(q, t={period}, lookahead_time={lookahead_time}, gain={gain})
    else:
      sync()
    end
  end
  stopj(4.0)
end
drawing_drake_servo()
"""

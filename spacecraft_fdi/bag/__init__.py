# SPDX-License-Identifier: Apache-2.0
"""MCAP bags in the rosbag2 profile: writer, reader, complete ros2msg schemas (ROS adapter).

Example:
    >>> import pathlib, tempfile
    >>> from sensor_msgs.msg import Imu
    >>> from spacecraft_fdi.bag import BagWriter, read_bag
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "out.mcap"
    >>> with BagWriter(path) as bag:
    ...     bag.write("/gyro", Imu(), log_time_ns=1_000_000_000)
    >>> for m in read_bag(path):
    ...     print(m.topic, m.msgtype, m.log_time_ns, m.message.angular_velocity.x)
    /gyro sensor_msgs/msg/Imu 1000000000 0.0
"""

from spacecraft_fdi.bag.reader import BagMessage, RawMessage, bag_topics, read_bag, read_bag_raw
from spacecraft_fdi.bag.schema import message_class, msgtype_of, ros2msg_schema
from spacecraft_fdi.bag.writer import BagWriter, sensor_qos_yaml, serialize

__all__ = ["BagMessage", "BagWriter", "RawMessage", "bag_topics", "message_class", "msgtype_of",
           "read_bag", "read_bag_raw", "ros2msg_schema", "sensor_qos_yaml", "serialize"]

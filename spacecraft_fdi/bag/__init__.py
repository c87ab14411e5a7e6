# SPDX-License-Identifier: Apache-2.0
"""MCAP bags in the rosbag2 profile: writer, reader, complete ros2msg schemas (ROS adapter).

Example:
    >>> from spacecraft_fdi.bag import BagWriter, read_bag          # doctest: +SKIP
    >>> with BagWriter("out.mcap") as bag:                            # doctest: +SKIP
    ...     bag.write("/gyro", imu_msg, log_time_ns=stamp_ns)
    >>> for m in read_bag("out.mcap"):                                # doctest: +SKIP
    ...     print(m.topic, m.msgtype, m.log_time_ns, m.message)
"""

from spacecraft_fdi.bag.reader import BagMessage, RawMessage, bag_topics, read_bag, read_bag_raw
from spacecraft_fdi.bag.schema import message_class, msgtype_of, ros2msg_schema
from spacecraft_fdi.bag.writer import BagWriter, sensor_qos_yaml, serialize

__all__ = ["BagMessage", "BagWriter", "RawMessage", "bag_topics", "message_class", "msgtype_of",
           "read_bag", "read_bag_raw", "ros2msg_schema", "sensor_qos_yaml", "serialize"]

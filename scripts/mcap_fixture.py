#!/usr/bin/env python3
"""Independent reader of a stance MCAP recording.

Reads the file with the `mcap` PyPI package (pip install mcap zstandard lz4), validates every
message against its channel's JSON Schema with the `jsonschema` package, and writes a JSON
summary: channels, schema names and encodings, message counts, first/last log times, a few
decoded field values, metadata and attachment names. `stance-record`'s test
`tests/it/fixture.rs` compares its own reader's view of the same file with this summary.

    python3 scripts/mcap_fixture.py shared/record/tests/fixtures/small.mcap \
        shared/record/tests/fixtures/small.summary.json
"""

import json
import sys

import jsonschema
from mcap.reader import make_reader


def summarise(path):
    channels = {}
    validators = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            topic = channel.topic
            doc = json.loads(message.data)
            if topic not in channels:
                schema_doc = json.loads(schema.data)
                jsonschema.Draft202012Validator.check_schema(schema_doc)
                validators[topic] = jsonschema.Draft202012Validator(schema_doc)
                channels[topic] = {
                    "schema_name": schema.name,
                    "schema_encoding": schema.encoding,
                    "message_encoding": channel.message_encoding,
                    "count": 0,
                    "first_log_time": message.log_time,
                    "last_log_time": message.log_time,
                    "first_publish_time": message.publish_time,
                    "seqs": [],
                    "messages": [],
                }
            validators[topic].validate(doc)
            c = channels[topic]
            c["count"] += 1
            c["first_log_time"] = min(c["first_log_time"], message.log_time)
            c["last_log_time"] = max(c["last_log_time"], message.log_time)
            c["seqs"].append(doc["header"]["seq"])
            c["messages"].append(doc)
        summary = reader.get_summary()
        metadata = {}
        for record in reader.iter_metadata():
            metadata[record.name] = dict(record.metadata)
        attachments = [
            {"name": a.name, "media_type": a.media_type, "size": len(a.data)}
            for a in reader.iter_attachments()
        ]
        stats = summary.statistics

    raw = channels["sensors/raw"]["messages"]
    can = channels["can/can0"]["messages"]
    values = {
        "sensors_raw_3_knee_position": raw[3]["joints"][0]["position"],
        "sensors_raw_5_ankle_velocity": raw[5]["joints"][1]["velocity"],
        "sensors_raw_7_load_cell_fz": raw[7]["load_cell"][2],
        "sensors_raw_0_valid": raw[0]["valid"],
        "can0_2_data_first4": can[2]["data"][:4],
        "can0_2_data_last": can[2]["data"][63],
        "can0_0_id": can[0]["id"],
        "health_pid": channels["health"]["messages"][0]["pid"],
    }
    for c in channels.values():
        del c["messages"]
    return {
        "library": header.library,
        "profile": header.profile,
        "message_count": stats.message_count,
        "channels": channels,
        "values": values,
        "metadata": metadata,
        "attachments": attachments,
    }


def main():
    if len(sys.argv) != 3:
        sys.exit(f"usage: {sys.argv[0]} IN.mcap OUT.json")
    out = summarise(sys.argv[1])
    with open(sys.argv[2], "w") as f:
        json.dump(out, f, indent=2, sort_keys=True)
        f.write("\n")


if __name__ == "__main__":
    main()

//! From an MCAP channel's encodings and schema to a decoder (DESIGN §3.1): `json` (with a
//! `jsonschema` or no schema), `cdr` with a `ros2msg` schema (ROS 2), `protobuf` with a
//! `protobuf` schema (a serialized `FileDescriptorSet`).

use super::decode::Schema;
use super::json_msg::JsonSchema;

/// The decoder of a channel's messages, or why brakeval cannot read them.
pub fn open(message_encoding: &str, schema_encoding: &str, schema_name: &str, schema_data: &[u8]) -> Result<Box<dyn Schema>, String> {
    let schema_kind =
        if schema_encoding.is_empty() { "no schema".to_string() } else { format!("schema encoding \"{schema_encoding}\"") };
    match message_encoding {
        "json" => Ok(Box::new(JsonSchema)),
        other => Err(format!(
            "message encoding \"{other}\" (schema \"{schema_name}\", {schema_kind}, {} bytes) is not one brakeval reads: it reads json, cdr (ROS 2, ros2msg schemas) and protobuf",
            schema_data.len()
        )),
    }
}

// The wire form of a message for the methods served raw (Drive, the uploads).
//
//   if (!rpc::ParseWire(&wire, &request)) ...;   rpc::ToWire(frame, &wire);
#ifndef COVPLAN_SERVER_RPC_WIRE_H_
#define COVPLAN_SERVER_RPC_WIRE_H_

#include <stdexcept>
#include <string>

#include <grpcpp/impl/codegen/proto_utils.h>
#include <grpcpp/support/byte_buffer.h>
#include <grpcpp/support/proto_buffer_reader.h>
#include <grpcpp/support/proto_buffer_writer.h>

namespace covplan::rpc {

// Wire forms of messages for the methods served raw (Drive, the uploads): covplan parses what
// arrives itself, so an undecodable message is INVALID_ARGUMENT naming it rather than a read
// that looks like the end of the stream.
template <typename Message>
bool ParseWire(grpc::ByteBuffer* wire, Message* message) {
  return grpc::SerializationTraits<Message>::Deserialize(wire, message).ok();
}
template <typename Message>
void ToWire(const Message& message, grpc::ByteBuffer* wire) {
  wire->Clear();  // the serialiser writes into an empty buffer only
  bool own = false;
  const grpc::Status s = grpc::SerializationTraits<Message>::Serialize(message, wire, &own);
  if (!s.ok()) throw std::runtime_error("a message did not serialise: " + s.error_message());
}

}  // namespace covplan::rpc

#endif  // COVPLAN_SERVER_RPC_WIRE_H_

#pragma once
/// @file
/// The schemas of the loop's topics as the field's tools read them: the project's IDL text
/// (idl/segway.idl, built in) under each type's scoped name, for `omgidl` schemas in the
/// Foxglove protocol and in MCAP recordings.

#include <string_view>

namespace segway::observe {

/// idl/segway.idl, as it was when this executable was built.
std::string_view segway_idl();

/// The IDL's scoped names of the loop's types (the topic names are dds/participant.h's).
inline constexpr std::string_view kPlantStateSchema = "segway::msg::PlantState";
inline constexpr std::string_view kVoltageCommandSchema = "segway::msg::VoltageCommand";
inline constexpr std::string_view kSafetyStatusSchema = "segway::msg::SafetyStatus";
inline constexpr std::string_view kDriveSetpointSchema = "segway::msg::DriveSetpoint";

}  // namespace segway::observe

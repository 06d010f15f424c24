// SPDX-License-Identifier: MIT
// libnidaqmx.so.1 entry points: error strings, device reset, and the system, device, task,
// channel and timing property getters a C or Python client uses to enumerate and inspect.
#include "bridge/daqmx/library.hpp"
#include "protocol/pci6221_facts.hpp"

using namespace hil::daqmx;
namespace pci6221 = hil::protocol::pci6221;

namespace {

const char* describe(int32 code) {
  switch (code) {
    case 0:
      return "No error.";
    case DAQmxWarningCAPIStringTruncatedToFitBuffer:
      return "The string has been truncated to fit the buffer.";
    case DAQmxWarningWaitForNextSampClkDetectedMissedSampClk:
    case -209802:
      return "DAQmxWaitForNextSampleClock detected one or more missed sample clocks since the last "
             "call.";
    case DAQmxErrorInvalidAttributeValue:
      return "Requested value is not a supported value for this property.";
    case DAQmxErrorAttributeInconsistentAcrossChannelsOnDevice:
      return "Property has a different value on the channels of the device it was asked for.";
    case DAQmxErrorAttrNotSupported:
      return "Specified property is not supported by the device or is not applicable to the task.";
    case DAQmxErrorBufferTooSmallForString:
      return "Buffer is too small to fit the string.";
    case DAQmxErrorReadBufferTooSmall:
      return "Buffer is too small to fit read data.";
    case DAQmxErrorAttrCannotBeSet:
      return "Specified property cannot be set.";
    case DAQmxErrorWriteBufferTooSmall:
      return "Buffer is too small to fit the data.";
    case DAQmxErrorAttrCannotBeReset:
      return "Specified property cannot be reset.";
    case DAQmxErrorCustomScaleDoesNotExist:
      return "Custom scale specified does not exist.";
    case DAQmxErrorGetPropertyNotOutputBufferedTask:
      return "Property can be read only for a buffered output task.";
    case DAQmxErrorActionNotSupportedTaskNotWatchdog:
      return "Action is not supported: the task is not a watchdog timer task.";
    case DAQmxErrorMinNotLessThanMax:
      return "Minimum is not less than maximum.";
    case DAQmxErrorInvalidSyntaxForPhysicalChannelRange:
      return "Syntax for a range of objects in the input string is invalid.";
    case DAQmxErrorInvalidChannel:
      return "Specified channel cannot be found in the task.";
    case DAQmxErrorInvalidTask:
      return "Task specified is invalid or does not exist.";
    case DAQmxErrorDuplicateTask:
      return "Task with the specified name already exists.";
    case DAQmxErrorIncorrectNumChannelsToWrite:
      return "Incorrect number of channels to write.";
    case DAQmxErrorPhysicalChanDoesNotExist:
      return "Physical channel specified does not exist on this device.";
    case DAQmxErrorInvalidDeviceID:
      return "Device identifier is invalid.";
    case DAQmxErrorNULLPtrForC_Api:
      return "NULL pointer was passed for a required parameter.";
    case DAQmxErrorSamplesWillNeverBeAvailable:
      return "Requested samples will never be available.";
    case DAQmxErrorSamplesNoLongerAvailable:
      return "Attempted to read samples that are no longer available.";
    case DAQmxErrorSamplesNotYetAvailable:
      return "Some or all of the samples requested have not yet been acquired.";
    case DAQmxErrorExtSampClkSrcNotSpecified:
      return "External sample clock source must be specified for this application.";
    case DAQmxErrorInvalidPhysChanType:
      return "Physical channel type is not valid for this operation.";
    case DAQmxErrorAttributeNotSupportedInTaskContext:
      return "Specified property is not supported by the device or is not applicable to the task.";
    case DAQmxErrorCannotReadWhenAutoStartFalseAndTaskNotRunningOrCommitted:
      return "Cannot read when auto start is false and the task is not running or committed.";
    case DAQmxErrorOperationTimedOut:
      return "The operation timed out.";
    case DAQmxErrorCannotPerformOpWhenTaskNotRunning:
      return "Cannot perform this operation when the task is not running.";
    case DAQmxErrorCanNotPerformOpWhenNoChansInTask:
      return "Cannot perform this operation because the task contains no channels.";
    case DAQmxErrorOneChanReadForMultiChanTask:
      return "A single-channel read was called on a task with more than one channel.";
    case DAQmxErrorWriteNumChansMismatch:
      return "The number of channels in the write does not match the task.";
    case DAQmxErrorCannotSetPropertyWhenTaskRunning:
      return "Specified property cannot be set while the task is running.";
    case DAQmxErrorMultiDevsInTask:
      return "The task contains channels from more than one device.";
    case DAQmxErrorMultiChanTypesInTask:
      return "Task cannot contain multiple channel types.";
    case DAQmxErrorDevCannotBeAccessed:
      return "Device cannot be accessed.";
    case DAQmxErrorPALResourceReserved:
      return "The specified resource is reserved.";
    default:
      return nullptr;
  }
}

}  // namespace

HIL_EXPORT int32 DAQmxGetErrorString(int32 errorCode, char errorString[], uInt32 bufferSize) {
  const char* d = describe(errorCode);
  const std::string text =
      d != nullptr ? d
                   : fmt::format("Unknown status code {} (not emulated by hil-bridge).", errorCode);
  return put_string(text, errorString, bufferSize);
}

HIL_EXPORT int32 DAQmxGetExtendedErrorInfo(char errorString[], uInt32 bufferSize) {
  return put_string(g_extended, errorString, bufferSize);
}

HIL_EXPORT int32 DAQmxResetDevice(const char deviceName[]) {
  return guarded("DAQmxResetDevice", [&] {
    if (deviceName == nullptr) throw Failure{DAQmxErrorNULLPtrForC_Api, "deviceName is NULL"};
    board(deviceName);
    for (auto& [id, t] : lib().tasks)
      if (!t.channels.empty() && t.channels.front().device == deviceName) {
        stop(t);
      }
    wire::DaqRequest q;
    q.op = wire::DaqOp::kReset;
    q.board = deviceName;
    daq(q);
    return 0;
  });
}

HIL_EXPORT int32 DAQmxGetSysDevNames(char* data, uInt32 bufferSize) {
  return guarded("DAQmxGetSysDevNames", [&] {
    std::string s;
    for (const auto& b : boards()) s += (s.empty() ? "" : ", ") + b.name;
    return put_string(s, data, bufferSize);
  });
}

// The emulated driver reports itself as NI-DAQmx 25.5.0 (the version docs/references/devices.md
// §3.6 lists).
HIL_EXPORT int32 DAQmxGetSysNIDAQMajorVersion(uInt32* data) {
  return guarded("DAQmxGetSysNIDAQMajorVersion", [&] {
    out(data, "data") = kNidaqMajor;
    return 0;
  });
}
HIL_EXPORT int32 DAQmxGetSysNIDAQMinorVersion(uInt32* data) {
  return guarded("DAQmxGetSysNIDAQMinorVersion", [&] {
    out(data, "data") = kNidaqMinor;
    return 0;
  });
}
HIL_EXPORT int32 DAQmxGetSysNIDAQUpdateVersion(uInt32* data) {
  return guarded("DAQmxGetSysNIDAQUpdateVersion", [&] {
    out(data, "data") = kNidaqUpdate;
    return 0;
  });
}

namespace {
const wire::BoardInfo& device_arg(const char* device) {
  if (device == nullptr) throw Failure{DAQmxErrorNULLPtrForC_Api, "device is NULL"};
  return board(device);
}
}  // namespace

HIL_EXPORT int32 DAQmxGetDevProductType(const char device[], char* data, uInt32 bufferSize) {
  return guarded("DAQmxGetDevProductType",
                 [&] { return put_string(device_arg(device).product_type, data, bufferSize); });
}
HIL_EXPORT int32 DAQmxGetDevProductCategory(const char device[], int32* data) {
  return guarded("DAQmxGetDevProductCategory", [&] {
    device_arg(device);
    out(data, "data") = DAQmx_Val_MSeriesDAQ;
    return 0;
  });
}
HIL_EXPORT int32 DAQmxGetDevProductNum(const char device[], uInt32* data) {
  return guarded("DAQmxGetDevProductNum", [&] {
    device_arg(device);
    out(data, "data") = pci6221::kPciDeviceId;  // docs/references/devices.md §3.1
    return 0;
  });
}
HIL_EXPORT int32 DAQmxGetDevSerialNum(const char device[], uInt32* data) {
  return guarded("DAQmxGetDevSerialNum", [&] {
    out(data, "data") = device_arg(device).serial_number;
    return 0;
  });
}
HIL_EXPORT int32 DAQmxGetDevAIPhysicalChans(const char device[], char* data, uInt32 bufferSize) {
  return guarded("DAQmxGetDevAIPhysicalChans", [&] {
    return put_string(list_of(device_arg(device).name, "ai", 16), data, bufferSize);
  });
}
HIL_EXPORT int32 DAQmxGetDevAOPhysicalChans(const char device[], char* data, uInt32 bufferSize) {
  return guarded("DAQmxGetDevAOPhysicalChans", [&] {
    return put_string(list_of(device_arg(device).name, "ao", 2), data, bufferSize);
  });
}
HIL_EXPORT int32 DAQmxGetDevCIPhysicalChans(const char device[], char* data, uInt32 bufferSize) {
  return guarded("DAQmxGetDevCIPhysicalChans", [&] {
    return put_string(list_of(device_arg(device).name, "ctr", 2), data, bufferSize);
  });
}
HIL_EXPORT int32 DAQmxGetDevDILines(const char device[], char* data, uInt32 bufferSize) {
  return guarded("DAQmxGetDevDILines", [&] {
    return put_string(list_of(device_arg(device).name, "port0/line", 8), data, bufferSize);
  });
}

HIL_EXPORT int32 DAQmxGetTaskName(TaskHandle h, char* data, uInt32 bufferSize) {
  return guarded("DAQmxGetTaskName", [&] { return put_string(task_of(h).name, data, bufferSize); });
}
HIL_EXPORT int32 DAQmxGetTaskNumChans(TaskHandle h, uInt32* data) {
  return guarded("DAQmxGetTaskNumChans", [&] {
    out(data, "data") = static_cast<uInt32>(task_of(h).channels.size());
    return 0;
  });
}
HIL_EXPORT int32 DAQmxGetTaskChannels(TaskHandle h, char* data, uInt32 bufferSize) {
  return guarded("DAQmxGetTaskChannels",
                 [&] { return put_string(channel_names(task_of(h)), data, bufferSize); });
}
HIL_EXPORT int32 DAQmxGetTaskNumDevices(TaskHandle h, uInt32* data) {
  return guarded("DAQmxGetTaskNumDevices", [&] {
    out(data, "data") = task_of(h).channels.empty() ? 0u : 1u;
    return 0;
  });
}
HIL_EXPORT int32 DAQmxGetTaskDevices(TaskHandle h, char* data, uInt32 bufferSize) {
  return guarded("DAQmxGetTaskDevices", [&] {
    const Task& t = task_of(h);
    return put_string(t.channels.empty() ? "" : t.channels.front().device, data, bufferSize);
  });
}

HIL_EXPORT int32 DAQmxGetChanType(TaskHandle h, const char channel[], int32* data) {
  return guarded("DAQmxGetChanType", [&] {
    const Channel& c = channel_of(task_of(h), channel);
    static constexpr int32 kTypes[] = {DAQmx_Val_AI, DAQmx_Val_AO, DAQmx_Val_CI, DAQmx_Val_DI,
                                       DAQmx_Val_DO};
    out(data, "data") = kTypes[static_cast<int>(c.type)];
    return 0;
  });
}
HIL_EXPORT int32 DAQmxGetPhysicalChanName(TaskHandle h, const char channel[], char* data,
                                          uInt32 bufferSize) {
  return guarded("DAQmxGetPhysicalChanName", [&] {
    return put_string(channel_of(task_of(h), channel).physical, data, bufferSize);
  });
}

namespace {
template <typename T, typename Get>
int32 channel_property(const char* fn, TaskHandle h, const char* channel, T* data, ChanType type,
                       Get get) {
  return guarded(fn, [&] {
    const Channel& c = channel_of(task_of(h), channel);
    if (c.type != type)
      throw Failure{DAQmxErrorAttributeNotSupportedInTaskContext,
                    fmt::format("{} does not apply to channel {}", fn, c.name)};
    out(data, "data") = get(c);
    return 0;
  });
}
}  // namespace

HIL_EXPORT int32 DAQmxGetAIMax(TaskHandle h, const char channel[], float64* data) {
  return channel_property("DAQmxGetAIMax", h, channel, data, ChanType::kAi,
                          [](const Channel& c) { return c.max; });
}
HIL_EXPORT int32 DAQmxGetAIMin(TaskHandle h, const char channel[], float64* data) {
  return channel_property("DAQmxGetAIMin", h, channel, data, ChanType::kAi,
                          [](const Channel& c) { return c.min; });
}
HIL_EXPORT int32 DAQmxGetAIRngHigh(TaskHandle h, const char channel[], float64* data) {
  return channel_property("DAQmxGetAIRngHigh", h, channel, data, ChanType::kAi,
                          [](const Channel& c) { return pci6221::kAiRangesV[c.range]; });
}
HIL_EXPORT int32 DAQmxGetAIRngLow(TaskHandle h, const char channel[], float64* data) {
  return channel_property("DAQmxGetAIRngLow", h, channel, data, ChanType::kAi,
                          [](const Channel& c) { return -pci6221::kAiRangesV[c.range]; });
}
HIL_EXPORT int32 DAQmxGetAITermCfg(TaskHandle h, const char channel[], int32* data) {
  return channel_property("DAQmxGetAITermCfg", h, channel, data, ChanType::kAi,
                          [](const Channel& c) { return c.terminal_config; });
}
HIL_EXPORT int32 DAQmxGetAOMax(TaskHandle h, const char channel[], float64* data) {
  return channel_property("DAQmxGetAOMax", h, channel, data, ChanType::kAo,
                          [](const Channel& c) { return c.max; });
}
HIL_EXPORT int32 DAQmxGetAOMin(TaskHandle h, const char channel[], float64* data) {
  return channel_property("DAQmxGetAOMin", h, channel, data, ChanType::kAo,
                          [](const Channel& c) { return c.min; });
}
HIL_EXPORT int32 DAQmxGetCIEncoderDecodingType(TaskHandle h, const char channel[], int32* data) {
  return channel_property("DAQmxGetCIEncoderDecodingType", h, channel, data, ChanType::kCi,
                          [](const Channel& c) { return c.decoding; });
}
HIL_EXPORT int32 DAQmxGetCIAngEncoderPulsesPerRev(TaskHandle h, const char channel[],
                                                  uInt32* data) {
  return channel_property("DAQmxGetCIAngEncoderPulsesPerRev", h, channel, data, ChanType::kCi,
                          [](const Channel& c) { return c.pulses_per_rev; });
}
HIL_EXPORT int32 DAQmxGetCILinEncoderDistPerPulse(TaskHandle h, const char channel[],
                                                  float64* data) {
  return channel_property("DAQmxGetCILinEncoderDistPerPulse", h, channel, data, ChanType::kCi,
                          [](const Channel& c) { return c.dist_per_pulse; });
}

namespace {
int32 get_term(const char* fn, TaskHandle h, const char* channel, int which, char* data,
               uInt32 size) {
  return guarded(fn, [&] {
    const Channel& c = channel_of(task_of(h), channel);
    return put_string(fmt::format("/{}/PFI{}", c.device, c.pfi[which]), data, size);
  });
}
int32 set_term(const char* fn, TaskHandle h, const char* channel, int which, const char* terminal) {
  return guarded(fn, [&] {
    Task& t = task_of(h);
    Channel& c = channel_of(t, channel);
    if (t.running)
      throw Failure{DAQmxErrorCannotSetPropertyWhenTaskRunning,
                    fmt::format("Task \"{}\" is running.", t.name)};
    c.pfi[which] = parse_pfi(terminal, c.device);
    return 0;
  });
}
}  // namespace

HIL_EXPORT int32 DAQmxGetCIEncoderAInputTerm(TaskHandle h, const char channel[], char* data,
                                             uInt32 bufferSize) {
  return get_term("DAQmxGetCIEncoderAInputTerm", h, channel, 0, data, bufferSize);
}
HIL_EXPORT int32 DAQmxGetCIEncoderBInputTerm(TaskHandle h, const char channel[], char* data,
                                             uInt32 bufferSize) {
  return get_term("DAQmxGetCIEncoderBInputTerm", h, channel, 1, data, bufferSize);
}
HIL_EXPORT int32 DAQmxGetCIEncoderZInputTerm(TaskHandle h, const char channel[], char* data,
                                             uInt32 bufferSize) {
  return get_term("DAQmxGetCIEncoderZInputTerm", h, channel, 2, data, bufferSize);
}
HIL_EXPORT int32 DAQmxSetCIEncoderAInputTerm(TaskHandle h, const char channel[],
                                             const char data[]) {
  return set_term("DAQmxSetCIEncoderAInputTerm", h, channel, 0, data);
}
HIL_EXPORT int32 DAQmxSetCIEncoderBInputTerm(TaskHandle h, const char channel[],
                                             const char data[]) {
  return set_term("DAQmxSetCIEncoderBInputTerm", h, channel, 1, data);
}
HIL_EXPORT int32 DAQmxSetCIEncoderZInputTerm(TaskHandle h, const char channel[],
                                             const char data[]) {
  return set_term("DAQmxSetCIEncoderZInputTerm", h, channel, 2, data);
}

HIL_EXPORT int32 DAQmxGetSampClkRate(TaskHandle h, float64* data) {
  return guarded("DAQmxGetSampClkRate", [&] {
    out(data, "data") = task_of(h).rate;
    return 0;
  });
}
HIL_EXPORT int32 DAQmxGetSampTimingType(TaskHandle h, int32* data) {
  return guarded("DAQmxGetSampTimingType", [&] {
    out(data, "data") = task_of(h).timed ? DAQmx_Val_SampClk : DAQmx_Val_OnDemand;
    return 0;
  });
}
HIL_EXPORT int32 DAQmxGetSampQuantSampMode(TaskHandle h, int32* data) {
  return guarded("DAQmxGetSampQuantSampMode", [&] {
    const Task& t = task_of(h);
    if (!t.timed)
      throw Failure{DAQmxErrorAttributeNotSupportedInTaskContext,
                    fmt::format("Task \"{}\" is on demand (no sample clock).", t.name)};
    out(data, "data") = t.mode;
    return 0;
  });
}
HIL_EXPORT int32 DAQmxGetSampQuantSampPerChan(TaskHandle h, uInt64* data) {
  return guarded("DAQmxGetSampQuantSampPerChan", [&] {
    out(data, "data") = task_of(h).samples;
    return 0;
  });
}

/* SPDX-License-Identifier: MIT
 * NIDAQmx.h for hil-bridge's drop-in libnidaqmx.so.1: the subset of the NI-DAQmx C API that
 * control loops use, written for this project from the documented API (types, signatures,
 * constant and status values: hil-bridge docs/references/devices.md §3.2-3.5). Modern 64-bit Linux
 * ABI: int32/uInt32 are 32 bits, TaskHandle is a pointer, calls are cdecl. What the emulated
 * library covers and how it differs from NI's: bridge/daqmx/README.md. */
#ifndef HIL_NIDAQMX_H
#define HIL_NIDAQMX_H

#ifdef __cplusplus
extern "C" {
#endif

typedef signed char int8;
typedef unsigned char uInt8;
typedef signed short int16;
typedef unsigned short uInt16;
typedef signed int int32;
typedef unsigned int uInt32;
typedef float float32;
typedef double float64;
typedef signed long long int64;
typedef unsigned long long uInt64;
typedef uInt32 bool32;
typedef void* TaskHandle;

#define CVICALLBACK
#define __CFUNC

#define DAQmxFailed(status) ((status) < 0)

/* Values */
#define DAQmx_Val_Cfg_Default (-1)
#define DAQmx_Val_Default (-1)
#define DAQmx_Val_Auto (-1)
#define DAQmx_Val_WaitInfinitely (-1.0)
#define DAQmx_Val_RSE 10083
#define DAQmx_Val_NRSE 10078
#define DAQmx_Val_Diff 10106
#define DAQmx_Val_PseudoDiff 12529
#define DAQmx_Val_Volts 10348
#define DAQmx_Val_FromCustomScale 10065
#define DAQmx_Val_Rising 10280
#define DAQmx_Val_Falling 10171
#define DAQmx_Val_FiniteSamps 10178
#define DAQmx_Val_ContSamps 10123
#define DAQmx_Val_HWTimedSinglePoint 12522
#define DAQmx_Val_OnDemand 10390
#define DAQmx_Val_SampClk 10388
#define DAQmx_Val_GroupByChannel 0
#define DAQmx_Val_GroupByScanNumber 1
#define DAQmx_Val_X1 10090
#define DAQmx_Val_X2 10091
#define DAQmx_Val_X4 10092
#define DAQmx_Val_TwoPulseCounting 10313
#define DAQmx_Val_AHighBHigh 10040
#define DAQmx_Val_AHighBLow 10041
#define DAQmx_Val_ALowBHigh 10042
#define DAQmx_Val_ALowBLow 10043
#define DAQmx_Val_Degrees 10146
#define DAQmx_Val_Radians 10273
#define DAQmx_Val_Ticks 10304
#define DAQmx_Val_Meters 10219
#define DAQmx_Val_Inches 10379
#define DAQmx_Val_CountUp 10128
#define DAQmx_Val_CountDown 10124
#define DAQmx_Val_ExtControlled 10326
#define DAQmx_Val_ChanPerLine 0
#define DAQmx_Val_ChanForAllLines 1
#define DAQmx_Val_AI 10100
#define DAQmx_Val_AO 10102
#define DAQmx_Val_DI 10151
#define DAQmx_Val_DO 10153
#define DAQmx_Val_CI 10131
#define DAQmx_Val_CO 10132
#define DAQmx_Val_MSeriesDAQ 14643
#define DAQmx_Val_None 10230
#define DAQmx_Val_FirstSample 10424
#define DAQmx_Val_CurrReadPos 10425
#define DAQmx_Val_RefTrig 10426
#define DAQmx_Val_FirstPretrigSamp 10427
#define DAQmx_Val_MostRecentSamp 10428
#define DAQmx_Val_CurrWritePos 10430
#define DAQmx_Val_OverwriteUnreadSamps 10252
#define DAQmx_Val_DoNotOverwriteUnreadSamps 10159
#define DAQmx_Val_WaitForInterrupt 12523
#define DAQmx_Val_Poll 12524
#define DAQmx_Val_Yield 12525
#define DAQmx_Val_Sleep 12547
#define DAQmx_Val_AllowRegen 10097
#define DAQmx_Val_DoNotAllowRegen 10158
#define DAQmx_Val_Voltage 10322
#define DAQmx_Val_PCI 12582
#define DAQmx_Val_Bits 10109
#define DAQmx_Val_CountEdges 10125
#define DAQmx_Val_Position_AngEncoder 10360
#define DAQmx_Val_Position_LinEncoder 10361
#define DAQmx_Val_Pulse_Freq 10119
#define DAQmx_Val_Bit_TermCfg_RSE (1 << 0)
#define DAQmx_Val_Bit_TermCfg_NRSE (1 << 1)
#define DAQmx_Val_Bit_TermCfg_Diff (1 << 2)
#define DAQmx_Val_Bit_TermCfg_PseudoDIFF (1 << 3)

#define DAQmx_Val_Task_Start 0
#define DAQmx_Val_Task_Stop 1
#define DAQmx_Val_Task_Verify 2
#define DAQmx_Val_Task_Commit 3
#define DAQmx_Val_Task_Reserve 4
#define DAQmx_Val_Task_Unreserve 5
#define DAQmx_Val_Task_Abort 6

/* Status codes (negative: error, positive: warning) */
#define DAQmxSuccess 0
#define DAQmxWarningCAPIStringTruncatedToFitBuffer 200026
#define DAQmxWarningWaitForNextSampClkDetectedMissedSampClk 209802
#define DAQmxErrorInvalidAttributeValue (-200077)
#define DAQmxErrorAttributeInconsistentAcrossChannelsOnDevice (-200106)
#define DAQmxErrorAttrNotSupported (-200197)
#define DAQmxErrorBufferTooSmallForString (-200228)
#define DAQmxErrorReadBufferTooSmall (-200229)
#define DAQmxErrorAttrCannotBeSet (-200231)
#define DAQmxErrorWriteBufferTooSmall (-200234)
#define DAQmxErrorAttrCannotBeReset (-200236)
#define DAQmxErrorCustomScaleDoesNotExist (-200378)
#define DAQmxErrorGetPropertyNotOutputBufferedTask (-200454)
#define DAQmxErrorPropertyNotSupportedNotOutputTask (-200456)
#define DAQmxErrorPropertyNotSupportedNotInputTask (-200457)
#define DAQmxErrorActionNotSupportedTaskNotWatchdog (-200635)
#define DAQmxErrorMinNotLessThanMax (-200082)
#define DAQmxErrorInvalidSyntaxForPhysicalChannelRange (-200086)
#define DAQmxErrorInvalidChannel (-200087)
#define DAQmxErrorInvalidTask (-200088)
#define DAQmxErrorDuplicateTask (-200089)
#define DAQmxErrorIncorrectNumChannelsToWrite (-200101)
#define DAQmxErrorPhysicalChanDoesNotExist (-200170)
#define DAQmxErrorInvalidDeviceID (-200220)
#define DAQmxErrorNULLPtrForC_Api (-200230)
#define DAQmxErrorSamplesWillNeverBeAvailable (-200278)
#define DAQmxErrorSamplesNoLongerAvailable (-200279)
#define DAQmxErrorSamplesNotYetAvailable (-200284)
#define DAQmxErrorExtSampClkSrcNotSpecified (-200303)
#define DAQmxErrorInvalidPhysChanType (-200430)
#define DAQmxErrorAttributeNotSupportedInTaskContext (-200452)
#define DAQmxErrorCannotReadWhenAutoStartFalseAndTaskNotRunningOrCommitted (-200473)
#define DAQmxErrorOperationTimedOut (-200474)
#define DAQmxErrorCannotPerformOpWhenTaskNotRunning (-200475)
#define DAQmxErrorCanNotPerformOpWhenNoChansInTask (-200478)
#define DAQmxErrorOneChanReadForMultiChanTask (-200523)
#define DAQmxErrorWriteNumChansMismatch (-200524)
#define DAQmxErrorCannotSetPropertyWhenTaskRunning (-200557)
#define DAQmxErrorMultiDevsInTask (-200558)
#define DAQmxErrorMultiChanTypesInTask (-200559)
#define DAQmxErrorDevCannotBeAccessed (-201003)
#define DAQmxErrorPALResourceReserved (-50103)
#define DAQmxErrorCannotRegisterDAQmxSoftwareEventWhileTaskIsRunning (-200960)
#define DAQmxErrorEveryNSamplesAcqIntoBufferEventNotSupportedByDevice (-200981)
#define DAQmxErrorEveryNSampsTransferredFromBufferEventNotSupportedByDevice (-200980)
#define DAQmxErrorBufferSizeNotMultipleOfEveryNSampsEventIntervalWhenDMA (-200877)

/* Software events: every N samples, done */
#define DAQmx_Val_Acquired_Into_Buffer 1
#define DAQmx_Val_Transferred_From_Buffer 2
#define DAQmx_Val_SynchronousEventCallbacks 1
typedef int32(__CFUNC* DAQmxEveryNSamplesEventCallbackPtr)(TaskHandle taskHandle,
                                                           int32 everyNsamplesEventType,
                                                           uInt32 nSamples, void* callbackData);
typedef int32(__CFUNC* DAQmxDoneEventCallbackPtr)(TaskHandle taskHandle, int32 status,
                                                  void* callbackData);

/* Task life cycle */
int32 __CFUNC DAQmxCreateTask(const char taskName[], TaskHandle* taskHandle);
int32 __CFUNC DAQmxStartTask(TaskHandle taskHandle);
int32 __CFUNC DAQmxStopTask(TaskHandle taskHandle);
int32 __CFUNC DAQmxClearTask(TaskHandle taskHandle);
int32 __CFUNC DAQmxTaskControl(TaskHandle taskHandle, int32 action);
int32 __CFUNC DAQmxIsTaskDone(TaskHandle taskHandle, bool32* isTaskDone);
int32 __CFUNC DAQmxWaitUntilTaskDone(TaskHandle taskHandle, float64 timeToWait);

/* Channels */
int32 __CFUNC DAQmxCreateAIVoltageChan(TaskHandle taskHandle, const char physicalChannel[],
                                       const char nameToAssignToChannel[], int32 terminalConfig,
                                       float64 minVal, float64 maxVal, int32 units,
                                       const char customScaleName[]);
int32 __CFUNC DAQmxCreateAOVoltageChan(TaskHandle taskHandle, const char physicalChannel[],
                                       const char nameToAssignToChannel[], float64 minVal,
                                       float64 maxVal, int32 units, const char customScaleName[]);
int32 __CFUNC DAQmxCreateCIAngEncoderChan(TaskHandle taskHandle, const char counter[],
                                          const char nameToAssignToChannel[], int32 decodingType,
                                          bool32 ZidxEnable, float64 ZidxVal, int32 ZidxPhase,
                                          int32 units, uInt32 pulsesPerRev, float64 initialAngle,
                                          const char customScaleName[]);
int32 __CFUNC DAQmxCreateCILinEncoderChan(TaskHandle taskHandle, const char counter[],
                                          const char nameToAssignToChannel[], int32 decodingType,
                                          bool32 ZidxEnable, float64 ZidxVal, int32 ZidxPhase,
                                          int32 units, float64 distPerPulse, float64 initialPos,
                                          const char customScaleName[]);
int32 __CFUNC DAQmxCreateCICountEdgesChan(TaskHandle taskHandle, const char counter[],
                                          const char nameToAssignToChannel[], int32 edge,
                                          uInt32 initialCount, int32 countDirection);
int32 __CFUNC DAQmxCreateDIChan(TaskHandle taskHandle, const char lines[],
                                const char nameToAssignToLines[], int32 lineGrouping);
int32 __CFUNC DAQmxCreateDOChan(TaskHandle taskHandle, const char lines[],
                                const char nameToAssignToLines[], int32 lineGrouping);

/* Timing */
int32 __CFUNC DAQmxCfgSampClkTiming(TaskHandle taskHandle, const char source[], float64 rate,
                                    int32 activeEdge, int32 sampleMode,
                                    uInt64 sampsPerChanToAcquire);
int32 __CFUNC DAQmxCfgImplicitTiming(TaskHandle taskHandle, int32 sampleMode,
                                     uInt64 sampsPerChanToAcquire);
int32 __CFUNC DAQmxWaitForNextSampleClock(TaskHandle taskHandle, float64 timeout, bool32* isLate);

int32 __CFUNC DAQmxRegisterEveryNSamplesEvent(TaskHandle task, int32 everyNsamplesEventType,
                                              uInt32 nSamples, uInt32 options,
                                              DAQmxEveryNSamplesEventCallbackPtr callbackFunction,
                                              void* callbackData);
int32 __CFUNC DAQmxRegisterDoneEvent(TaskHandle task, uInt32 options,
                                     DAQmxDoneEventCallbackPtr callbackFunction,
                                     void* callbackData);

/* Read and write */
int32 __CFUNC DAQmxReadAnalogF64(TaskHandle taskHandle, int32 numSampsPerChan, float64 timeout,
                                 bool32 fillMode, float64 readArray[], uInt32 arraySizeInSamps,
                                 int32* sampsPerChanRead, bool32* reserved);
int32 __CFUNC DAQmxReadAnalogScalarF64(TaskHandle taskHandle, float64 timeout, float64* value,
                                       bool32* reserved);
int32 __CFUNC DAQmxReadBinaryI16(TaskHandle taskHandle, int32 numSampsPerChan, float64 timeout,
                                 bool32 fillMode, int16 readArray[], uInt32 arraySizeInSamps,
                                 int32* sampsPerChanRead, bool32* reserved);
int32 __CFUNC DAQmxReadBinaryI32(TaskHandle taskHandle, int32 numSampsPerChan, float64 timeout,
                                 bool32 fillMode, int32 readArray[], uInt32 arraySizeInSamps,
                                 int32* sampsPerChanRead, bool32* reserved);
int32 __CFUNC DAQmxReadRaw(TaskHandle taskHandle, int32 numSampsPerChan, float64 timeout,
                           void* readArray, uInt32 arraySizeInBytes, int32* sampsRead,
                           int32* numBytesPerSamp, bool32* reserved);
int32 __CFUNC DAQmxReadCounterF64(TaskHandle taskHandle, int32 numSampsPerChan, float64 timeout,
                                  float64 readArray[], uInt32 arraySizeInSamps,
                                  int32* sampsPerChanRead, bool32* reserved);
int32 __CFUNC DAQmxReadCounterScalarF64(TaskHandle taskHandle, float64 timeout, float64* value,
                                        bool32* reserved);
int32 __CFUNC DAQmxReadCounterU32(TaskHandle taskHandle, int32 numSampsPerChan, float64 timeout,
                                  uInt32 readArray[], uInt32 arraySizeInSamps,
                                  int32* sampsPerChanRead, bool32* reserved);
int32 __CFUNC DAQmxReadCounterScalarU32(TaskHandle taskHandle, float64 timeout, uInt32* value,
                                        bool32* reserved);
int32 __CFUNC DAQmxReadDigitalU32(TaskHandle taskHandle, int32 numSampsPerChan, float64 timeout,
                                  bool32 fillMode, uInt32 readArray[], uInt32 arraySizeInSamps,
                                  int32* sampsPerChanRead, bool32* reserved);
int32 __CFUNC DAQmxReadDigitalLines(TaskHandle taskHandle, int32 numSampsPerChan, float64 timeout,
                                    bool32 fillMode, uInt8 readArray[], uInt32 arraySizeInBytes,
                                    int32* sampsPerChanRead, int32* numBytesPerSamp,
                                    bool32* reserved);
int32 __CFUNC DAQmxWriteDigitalLines(TaskHandle taskHandle, int32 numSampsPerChan, bool32 autoStart,
                                     float64 timeout, bool32 dataLayout, const uInt8 writeArray[],
                                     int32* sampsPerChanWritten, bool32* reserved);
int32 __CFUNC DAQmxReadCounterF64Ex(TaskHandle taskHandle, int32 numSampsPerChan, float64 timeout,
                                    bool32 fillMode, float64 readArray[], uInt32 arraySizeInSamps,
                                    int32* sampsPerChanRead, bool32* reserved);
int32 __CFUNC DAQmxReadDigitalScalarU32(TaskHandle taskHandle, float64 timeout, uInt32* value,
                                        bool32* reserved);
int32 __CFUNC DAQmxWriteAnalogF64(TaskHandle taskHandle, int32 numSampsPerChan, bool32 autoStart,
                                  float64 timeout, bool32 dataLayout, const float64 writeArray[],
                                  int32* sampsPerChanWritten, bool32* reserved);
int32 __CFUNC DAQmxWriteAnalogScalarF64(TaskHandle taskHandle, bool32 autoStart, float64 timeout,
                                        float64 value, bool32* reserved);
int32 __CFUNC DAQmxWriteDigitalU32(TaskHandle taskHandle, int32 numSampsPerChan, bool32 autoStart,
                                   float64 timeout, bool32 dataLayout, const uInt32 writeArray[],
                                   int32* sampsPerChanWritten, bool32* reserved);
int32 __CFUNC DAQmxWriteDigitalScalarU32(TaskHandle taskHandle, bool32 autoStart, float64 timeout,
                                         uInt32 value, bool32* reserved);

/* Errors and devices */
int32 __CFUNC DAQmxGetErrorString(int32 errorCode, char errorString[], uInt32 bufferSize);
int32 __CFUNC DAQmxGetExtendedErrorInfo(char errorString[], uInt32 bufferSize);
int32 __CFUNC DAQmxResetDevice(const char deviceName[]);

/* NI's generic attribute functions (the interface NI's Python package uses for every property).
 * Getters: `value` points to the attribute's type; a string or array attribute takes one more
 * argument, the buffer's size (bytes for a string, elements for an array), and a size of 0
 * returns the size needed. Setters take the value itself after `attribute` (a string as
 * const char*). Attribute ids: below. Coverage: bridge/daqmx/README.md. */
int32 DAQmxGetSystemInfoAttribute(int32 attribute, void* value, ...);
int32 DAQmxGetDeviceAttribute(const char deviceName[], int32 attribute, void* value, ...);
int32 DAQmxGetPhysicalChanAttribute(const char physicalChannel[], int32 attribute, void* value,
                                    ...);
int32 DAQmxGetTaskAttribute(TaskHandle taskHandle, int32 attribute, void* value, ...);
int32 DAQmxGetChanAttribute(TaskHandle taskHandle, const char channel[], int32 attribute,
                            void* value, ...);
int32 DAQmxSetChanAttribute(TaskHandle taskHandle, const char channel[], int32 attribute, ...);
int32 __CFUNC DAQmxResetChanAttribute(TaskHandle taskHandle, const char channel[], int32 attribute);
int32 DAQmxGetTimingAttribute(TaskHandle taskHandle, int32 attribute, void* value, ...);
int32 DAQmxSetTimingAttribute(TaskHandle taskHandle, int32 attribute, ...);
int32 __CFUNC DAQmxResetTimingAttribute(TaskHandle taskHandle, int32 attribute);
int32 DAQmxGetTimingAttributeEx(TaskHandle taskHandle, const char deviceNames[], int32 attribute,
                                void* value, ...);
int32 DAQmxSetTimingAttributeEx(TaskHandle taskHandle, const char deviceNames[], int32 attribute,
                                ...);
int32 __CFUNC DAQmxResetTimingAttributeEx(TaskHandle taskHandle, const char deviceNames[],
                                          int32 attribute);
int32 DAQmxGetTrigAttribute(TaskHandle taskHandle, int32 attribute, void* value, ...);
int32 DAQmxSetTrigAttribute(TaskHandle taskHandle, int32 attribute, ...);
int32 __CFUNC DAQmxResetTrigAttribute(TaskHandle taskHandle, int32 attribute);
int32 DAQmxGetReadAttribute(TaskHandle taskHandle, int32 attribute, void* value, ...);
int32 DAQmxSetReadAttribute(TaskHandle taskHandle, int32 attribute, ...);
int32 __CFUNC DAQmxResetReadAttribute(TaskHandle taskHandle, int32 attribute);
int32 DAQmxGetWriteAttribute(TaskHandle taskHandle, int32 attribute, void* value, ...);
int32 DAQmxSetWriteAttribute(TaskHandle taskHandle, int32 attribute, ...);
int32 __CFUNC DAQmxResetWriteAttribute(TaskHandle taskHandle, int32 attribute);
int32 DAQmxGetExportedSignalAttribute(TaskHandle taskHandle, int32 attribute, void* value, ...);
int32 DAQmxSetExportedSignalAttribute(TaskHandle taskHandle, int32 attribute, ...);
int32 __CFUNC DAQmxResetExportedSignalAttribute(TaskHandle taskHandle, int32 attribute);
int32 DAQmxGetScaleAttribute(const char scaleName[], int32 attribute, void* value, ...);
int32 DAQmxSetScaleAttribute(const char scaleName[], int32 attribute, ...);
int32 DAQmxGetWatchdogAttribute(TaskHandle taskHandle, const char lines[], int32 attribute,
                                void* value, ...);
int32 DAQmxSetWatchdogAttribute(TaskHandle taskHandle, const char lines[], int32 attribute, ...);
int32 __CFUNC DAQmxResetWatchdogAttribute(TaskHandle taskHandle, const char lines[],
                                          int32 attribute);

/* Attribute ids (NI's published values) */
#define DAQmx_Sys_GlobalChans 0x1265
#define DAQmx_Sys_Scales 0x1266
#define DAQmx_Sys_Tasks 0x1267
#define DAQmx_Sys_DevNames 0x193B
#define DAQmx_Sys_NIDAQMajorVersion 0x1272
#define DAQmx_Sys_NIDAQMinorVersion 0x1923
#define DAQmx_Sys_NIDAQUpdateVersion 0x2F22
#define DAQmx_Dev_IsSimulated 0x22CA
#define DAQmx_Dev_ProductCategory 0x29A9
#define DAQmx_Dev_ProductType 0x0631
#define DAQmx_Dev_ProductNum 0x231D
#define DAQmx_Dev_SerialNum 0x0632
#define DAQmx_Dev_AI_PhysicalChans 0x231E
#define DAQmx_Dev_AI_SupportedMeasTypes 0x2FD2
#define DAQmx_Dev_AI_MaxSingleChanRate 0x298C
#define DAQmx_Dev_AI_MaxMultiChanRate 0x298D
#define DAQmx_Dev_AI_MinRate 0x298E
#define DAQmx_Dev_AI_SimultaneousSamplingSupported 0x298F
#define DAQmx_Dev_AI_VoltageRngs 0x2990
#define DAQmx_Dev_AO_PhysicalChans 0x231F
#define DAQmx_Dev_AO_SupportedOutputTypes 0x2FD3
#define DAQmx_Dev_AO_VoltageRngs 0x299B
#define DAQmx_Dev_DI_Lines 0x2320
#define DAQmx_Dev_DI_Ports 0x2321
#define DAQmx_Dev_DO_Lines 0x2322
#define DAQmx_Dev_DO_Ports 0x2323
#define DAQmx_Dev_CI_PhysicalChans 0x2324
#define DAQmx_Dev_CI_SupportedMeasTypes 0x2FD4
#define DAQmx_Dev_CI_MaxSize 0x299F
#define DAQmx_Dev_CI_MaxTimebase 0x29A0
#define DAQmx_Dev_CO_PhysicalChans 0x2325
#define DAQmx_Dev_BusType 0x2326
#define DAQmx_Dev_Terminals 0x2A40
#define DAQmx_Dev_AnlgTrigSupported 0x2984
#define DAQmx_Dev_DigTrigSupported 0x2985
#define DAQmx_PhysicalChan_AI_SupportedMeasTypes 0x2FD7
#define DAQmx_PhysicalChan_AI_TermCfgs 0x2342
#define DAQmx_PhysicalChan_AO_SupportedOutputTypes 0x2FD9
#define DAQmx_PhysicalChan_AO_TermCfgs 0x29A3
#define DAQmx_PhysicalChan_DI_PortWidth 0x29A4
#define DAQmx_PhysicalChan_DO_PortWidth 0x29A7
#define DAQmx_PhysicalChan_CI_SupportedMeasTypes 0x2FDA
#define DAQmx_PhysicalChan_TEDS_MfgID 0x21DA
#define DAQmx_Task_Name 0x1276
#define DAQmx_Task_Channels 0x1273
#define DAQmx_Task_NumChans 0x2181
#define DAQmx_Task_Devices 0x230E
#define DAQmx_Task_NumDevices 0x29BA
#define DAQmx_Task_Complete 0x1274
#define DAQmx_ChanType 0x187F
#define DAQmx_PhysicalChanName 0x18F5
#define DAQmx_ChanDescr 0x1926
#define DAQmx_ChanIsGlobal 0x2304
#define DAQmx_AI_Max 0x17DD
#define DAQmx_AI_Min 0x17DE
#define DAQmx_AI_MeasType 0x0695
#define DAQmx_AI_Voltage_Units 0x1094
#define DAQmx_AI_TermCfg 0x1097
#define DAQmx_AI_Rng_High 0x1815
#define DAQmx_AI_Rng_Low 0x1816
#define DAQmx_AI_Resolution 0x1765
#define DAQmx_AI_ResolutionUnits 0x1764
#define DAQmx_AI_Gain 0x1818
#define DAQmx_AO_Max 0x1186
#define DAQmx_AO_Min 0x1187
#define DAQmx_AO_OutputType 0x1108
#define DAQmx_AO_Voltage_Units 0x1184
#define DAQmx_AO_TermCfg 0x188E
#define DAQmx_AO_DAC_Rng_High 0x182E
#define DAQmx_AO_DAC_Rng_Low 0x182D
#define DAQmx_AO_Resolution 0x182C
#define DAQmx_CI_MeasType 0x18A0
#define DAQmx_CI_Encoder_DecodingType 0x21E6
#define DAQmx_CI_Encoder_AInputTerm 0x219D
#define DAQmx_CI_Encoder_BInputTerm 0x219E
#define DAQmx_CI_Encoder_ZInputTerm 0x219F
#define DAQmx_CI_Encoder_ZIndexEnable 0x0890
#define DAQmx_CI_Encoder_ZIndexVal 0x0888
#define DAQmx_CI_Encoder_ZIndexPhase 0x0889
#define DAQmx_CI_AngEncoder_Units 0x18A6
#define DAQmx_CI_AngEncoder_PulsesPerRev 0x0875
#define DAQmx_CI_AngEncoder_InitialAngle 0x0881
#define DAQmx_CI_LinEncoder_Units 0x18A9
#define DAQmx_CI_LinEncoder_DistPerPulse 0x0911
#define DAQmx_CI_LinEncoder_InitialPos 0x0915
#define DAQmx_CI_CountEdges_ActiveEdge 0x0697
#define DAQmx_CI_CountEdges_Dir 0x0696
#define DAQmx_CI_CountEdges_InitialCnt 0x0698
#define DAQmx_DI_NumLines 0x2178
#define DAQmx_DO_NumLines 0x2179
#define DAQmx_SampQuant_SampMode 0x1300
#define DAQmx_SampQuant_SampPerChan 0x1310
#define DAQmx_SampTimingType 0x1347
#define DAQmx_SampClk_Rate 0x1344
#define DAQmx_SampClk_MaxRate 0x22C8
#define DAQmx_SampClk_Src 0x1852
#define DAQmx_SampClk_ActiveEdge 0x1301
#define DAQmx_StartTrig_Type 0x1393
#define DAQmx_RefTrig_Type 0x1419
#define DAQmx_PauseTrig_Type 0x1366
#define DAQmx_ArmStartTrig_Type 0x1414
#define DAQmx_Read_RelativeTo 0x190A
#define DAQmx_Read_Offset 0x190B
#define DAQmx_Read_ReadAllAvailSamp 0x1215
#define DAQmx_Read_AutoStart 0x1826
#define DAQmx_Read_OverWrite 0x1211
#define DAQmx_Read_CurrReadPos 0x1221
#define DAQmx_Read_AvailSampPerChan 0x1223
#define DAQmx_Read_TotalSampPerChanAcquired 0x192A
#define DAQmx_Read_NumChans 0x217B
#define DAQmx_Read_ChannelsToRead 0x1823
#define DAQmx_Read_DigitalLines_NumBooleansPerChan 0x217C
#define DAQmx_Write_DigitalLines_NumBooleansPerChan 0x217F
#define DAQmx_Read_WaitMode 0x2232
#define DAQmx_Read_SleepTime 0x22B0
#define DAQmx_Read_RawDataWidth 0x217A
#define DAQmx_Write_RegenMode 0x1453
#define DAQmx_Write_CurrWritePos 0x1458
#define DAQmx_Write_SpaceAvail 0x1460
#define DAQmx_Write_TotalSampPerChanGenerated 0x192B
#define DAQmx_Write_NumChans 0x217E
#define DAQmx_Write_RawDataWidth 0x217D
#define DAQmx_Exported_SampClk_OutputTerm 0x1663
#define DAQmx_Exported_StartTrig_OutputTerm 0x0584
#define DAQmx_Exported_CtrOutEvent_OutputTerm 0x1717
#define DAQmx_Scale_Descr 0x1226
#define DAQmx_Scale_Type 0x1929
#define DAQmx_Watchdog_Timeout 0x21A9
#define DAQmx_Watchdog_HasExpired 0x21A8

/* Properties: system, device, task, channel, timing. String getters take (char *data,
 * uInt32 bufferSize); bufferSize 0 returns the size needed, including the terminating NUL. */
int32 __CFUNC DAQmxGetSysDevNames(char* data, uInt32 bufferSize);
int32 __CFUNC DAQmxGetSysNIDAQMajorVersion(uInt32* data);
int32 __CFUNC DAQmxGetSysNIDAQMinorVersion(uInt32* data);
int32 __CFUNC DAQmxGetSysNIDAQUpdateVersion(uInt32* data);
int32 __CFUNC DAQmxGetDevProductType(const char device[], char* data, uInt32 bufferSize);
int32 __CFUNC DAQmxGetDevProductCategory(const char device[], int32* data);
int32 __CFUNC DAQmxGetDevProductNum(const char device[], uInt32* data);
int32 __CFUNC DAQmxGetDevSerialNum(const char device[], uInt32* data);
int32 __CFUNC DAQmxGetDevAIPhysicalChans(const char device[], char* data, uInt32 bufferSize);
int32 __CFUNC DAQmxGetDevAOPhysicalChans(const char device[], char* data, uInt32 bufferSize);
int32 __CFUNC DAQmxGetDevCIPhysicalChans(const char device[], char* data, uInt32 bufferSize);
int32 __CFUNC DAQmxGetDevDILines(const char device[], char* data, uInt32 bufferSize);
int32 __CFUNC DAQmxGetTaskName(TaskHandle taskHandle, char* data, uInt32 bufferSize);
int32 __CFUNC DAQmxGetTaskNumChans(TaskHandle taskHandle, uInt32* data);
int32 __CFUNC DAQmxGetTaskChannels(TaskHandle taskHandle, char* data, uInt32 bufferSize);
int32 __CFUNC DAQmxGetTaskNumDevices(TaskHandle taskHandle, uInt32* data);
int32 __CFUNC DAQmxGetTaskDevices(TaskHandle taskHandle, char* data, uInt32 bufferSize);
int32 __CFUNC DAQmxGetChanType(TaskHandle taskHandle, const char channel[], int32* data);
int32 __CFUNC DAQmxGetPhysicalChanName(TaskHandle taskHandle, const char channel[], char* data,
                                       uInt32 bufferSize);
int32 __CFUNC DAQmxGetAIMax(TaskHandle taskHandle, const char channel[], float64* data);
int32 __CFUNC DAQmxGetAIMin(TaskHandle taskHandle, const char channel[], float64* data);
int32 __CFUNC DAQmxGetAIRngHigh(TaskHandle taskHandle, const char channel[], float64* data);
int32 __CFUNC DAQmxGetAIRngLow(TaskHandle taskHandle, const char channel[], float64* data);
int32 __CFUNC DAQmxGetAITermCfg(TaskHandle taskHandle, const char channel[], int32* data);
int32 __CFUNC DAQmxGetAOMax(TaskHandle taskHandle, const char channel[], float64* data);
int32 __CFUNC DAQmxGetAOMin(TaskHandle taskHandle, const char channel[], float64* data);
int32 __CFUNC DAQmxGetCIEncoderDecodingType(TaskHandle taskHandle, const char channel[],
                                            int32* data);
int32 __CFUNC DAQmxGetCIAngEncoderPulsesPerRev(TaskHandle taskHandle, const char channel[],
                                               uInt32* data);
int32 __CFUNC DAQmxGetCILinEncoderDistPerPulse(TaskHandle taskHandle, const char channel[],
                                               float64* data);
int32 __CFUNC DAQmxGetCIEncoderAInputTerm(TaskHandle taskHandle, const char channel[], char* data,
                                          uInt32 bufferSize);
int32 __CFUNC DAQmxGetCIEncoderBInputTerm(TaskHandle taskHandle, const char channel[], char* data,
                                          uInt32 bufferSize);
int32 __CFUNC DAQmxGetCIEncoderZInputTerm(TaskHandle taskHandle, const char channel[], char* data,
                                          uInt32 bufferSize);
int32 __CFUNC DAQmxSetCIEncoderAInputTerm(TaskHandle taskHandle, const char channel[],
                                          const char data[]);
int32 __CFUNC DAQmxSetCIEncoderBInputTerm(TaskHandle taskHandle, const char channel[],
                                          const char data[]);
int32 __CFUNC DAQmxSetCIEncoderZInputTerm(TaskHandle taskHandle, const char channel[],
                                          const char data[]);
int32 __CFUNC DAQmxGetSampClkRate(TaskHandle taskHandle, float64* data);
int32 __CFUNC DAQmxGetSampTimingType(TaskHandle taskHandle, int32* data);
int32 __CFUNC DAQmxGetSampQuantSampMode(TaskHandle taskHandle, int32* data);
int32 __CFUNC DAQmxGetSampQuantSampPerChan(TaskHandle taskHandle, uInt64* data);

#ifdef __cplusplus
}
#endif

#endif /* HIL_NIDAQMX_H */

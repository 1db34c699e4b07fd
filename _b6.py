import time, numpy as np, rerun as rr
s = rr.RecordingStream("x"); s.save("/tmp/y.rrd")
N=300
P=np.random.rand(95,3); Q=np.random.rand(95,4)
def T(f, label):
    f()
    t=time.perf_counter()
    for i in range(N): f()
    print(label, round((time.perf_counter()-t)/N*1e3, 3), "ms")
T(lambda: rr.Transform3D.columns(translation=P, quaternion=Q), "T.columns f64")
P32=P.astype(np.float32); Q32=Q.astype(np.float32)
T(lambda: rr.Transform3D.columns(translation=P32, quaternion=Q32), "T.columns f32")
idx=[rr.TimeColumn("frame", sequence=np.arange(95)), rr.TimeColumn("sim_time", duration=np.arange(95)*0.01)]
c=rr.Transform3D.columns(translation=P32, quaternion=Q32)
T(lambda: s.send_columns("b", indexes=idx, columns=c), "send")
T(lambda: s.send_columns("b", indexes=idx, columns=rr.Transform3D.columns(translation=P32, quaternion=Q32)), "both")
t=time.perf_counter(); s.flush(); print("flush", time.perf_counter()-t)

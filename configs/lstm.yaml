# D3P with DKO replaced by an LSTM (ablation, paper Table III "rp. DKO w/ LSTM"; the authors'
# D3P_LSTM): both branches and the switch, no Koopman terms; the visual branch is conditioned
# on the last hidden state of LSTM(Z = 128 -> 64, one layer) over the features of 8 frames 4
# apart ending at t (frame 0 repeated before the episode start). The authors feed the frame
# at t 8 times (a bug): lstm_authors: true reproduces it.
preset: paper
dko: false
reg_lambda: 0.0
visual_condition: lstm
lstm_frames: 8
lstm_stride: 4
lstm_hidden: 64
fused_dim: 64

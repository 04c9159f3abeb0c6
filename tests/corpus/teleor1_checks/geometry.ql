% Qu-Prolog code that TeleoR 1.0 loads for foreign.qlg (teleor does not run it).
distance(X, Y, D) :- D is abs(X - Y).
beep(N) :- write(beep(N)), nl.
